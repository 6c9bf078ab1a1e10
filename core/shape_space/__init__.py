"""The 3D shape space: encoder E_S (TSDF grid -> shape code z), decoder D_S (z -> SDF field),
coarse-to-fine meshing, training and evaluation, one model per category.
"""

from core.shape_space.meshing import MeshingConfig, decode_grid, extract_mesh
from core.shape_space.model import ShapeDecoder, ShapeEncoder, ShapeSpace, ShapeSpaceConfig
from core.shape_space.space import SHAPE_SPACE_DIR, ShapeSpaceModel, export_bundle, load_shape_space

__all__ = [
    "SHAPE_SPACE_DIR",
    "MeshingConfig",
    "ShapeDecoder",
    "ShapeEncoder",
    "ShapeSpace",
    "ShapeSpaceConfig",
    "ShapeSpaceModel",
    "decode_grid",
    "export_bundle",
    "extract_mesh",
    "load_shape_space",
]
