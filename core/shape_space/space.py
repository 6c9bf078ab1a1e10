"""A trained shape space as the engine uses it: load a bundle, encode shapes, decode meshes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import trimesh

from core.bundle import BundleError, build_module, load_bundle, save_bundle
from core.errors import raise_if_out_of_memory
from core.resources import RESOURCES
from core.shape_space.meshing import Box, MeshingConfig, decode_grid, extract_mesh
from core.shape_space.model import ShapeSpace, ShapeSpaceConfig
from core.shape_space.train import KIND, VERSION
from core.shapes import Shape, sdf_grid

SHAPE_SPACE_DIR = RESOURCES / "shape_space"
DEFAULT_MESHING = MeshingConfig()


class ShapeSpaceModel:
    """E_S and D_S of one category, float32 on the CPU, ready for the slider."""

    def __init__(self, net: ShapeSpace, manifest: dict, meshing: MeshingConfig = DEFAULT_MESHING):
        self.net = net.eval().requires_grad_(False)  # the engine never trains it (fitting moves a volume, not weights)
        self.manifest = manifest
        self.meshing = meshing
        self.category = manifest.get("category", "")

    @property
    def config(self) -> ShapeSpaceConfig:
        return self.net.cfg

    @torch.inference_mode()
    def encode_grids(self, tsdf: np.ndarray) -> np.ndarray:
        """E_S on (N, R, R, R) TSDF grids at the encoder's resolution -> (N, 256)."""
        grids = torch.as_tensor(np.asarray(tsdf, dtype=np.float32))
        r = self.config.input_resolution
        if grids.dim() != 4 or tuple(grids.shape[1:]) != (r, r, r):
            raise ValueError(f"E_S takes (N, {r}, {r}, {r}) TSDF grids, got {tuple(grids.shape)}")
        return self.net.encode(grids).numpy()

    def encode_shape(self, shape: Shape) -> np.ndarray:
        """z̄ = E_S(S) of a procedural shape."""
        return self.encode_grids(sdf_grid(shape, self.config.input_resolution)[None])[0]

    @torch.inference_mode()
    def sdf(self, z: np.ndarray, points: np.ndarray) -> np.ndarray:
        """D_S(z) at (N, 3) points."""
        zt = torch.as_tensor(np.asarray(z, np.float32)).reshape(1, -1)
        pts = torch.as_tensor(np.asarray(points, np.float32)).reshape(1, -1, 3)
        return self.net.decoder(zt, pts)[0].numpy()

    def resolution(self, which: str | int) -> int:
        if isinstance(which, str):
            if which not in ("preview", "final"):
                raise ValueError(f"resolution must be 'preview', 'final' or a grid size, got {which!r}")
            return getattr(self.meshing, which)
        return int(which)

    @torch.inference_mode()
    def volume(self, z: np.ndarray) -> torch.Tensor:
        """D_S's feature volume V(z), (1, C, V, V, V) over the unit cube."""
        return self.net.decoder.volume(torch.as_tensor(np.asarray(z, np.float32)).reshape(1, -1))

    @torch.inference_mode()
    def blend(self, z: np.ndarray, keep: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
        """m · V(z) + (1 − m) · ``keep``: z's features where ``weights`` (V³ or (1, 1, V, V, V))
        is 1, the volume ``keep``'s where it is 0 (core.explore.local)."""
        m = torch.as_tensor(weights, dtype=torch.float32).reshape(1, 1, *keep.shape[2:])
        return torch.lerp(keep, self.volume(z), m)

    def decode_grid(
        self,
        z: np.ndarray | None,
        resolution: str | int = "preview",
        volume: torch.Tensor | None = None,
        within: Box | None = None,
    ) -> np.ndarray:
        """D_S(z) on a grid, or the field of a feature ``volume`` (:meth:`blend`) in place of z's;
        exact only ``within`` a box where one is given (:func:`core.shape_space.meshing.decode_grid`)."""
        grid, _ = decode_grid(self.net.decoder, z, self.resolution(resolution), self.meshing, volume, within)
        return grid

    def extract_mesh(
        self, z: np.ndarray | None, resolution: str | int = "preview", volume: torch.Tensor | None = None
    ) -> trimesh.Trimesh:
        """Mesh of D_S(z) (or of a feature ``volume``): ``preview`` (65³ near the surface) for the
        slider, ``final`` (129³) for export."""
        return extract_mesh(self.net.decoder, z, self.resolution(resolution), self.meshing, volume)


def export_bundle(model: ShapeSpace, folder: Path, manifest: dict, dtype: torch.dtype = torch.float16) -> Path:
    """Write a trained shape space as a bundle (fp16 weights by default)."""
    enc = {k: v.to(dtype) if v.is_floating_point() else v for k, v in model.encoder.state_dict().items()}
    dec = {k: v.to(dtype) if v.is_floating_point() else v for k, v in model.decoder.state_dict().items()}
    full = {
        "kind": KIND,
        "version": VERSION,
        "config": model.cfg.to_json(),
        "weights_dtype": str(dtype).replace("torch.", ""),
        **manifest,
    }
    return save_bundle(folder, {"encoder": enc, "decoder": dec}, full)


def load_shape_space(category_or_folder: str | Path, root: Path | None = None) -> ShapeSpaceModel:
    """The shipped shape space of a category (or the bundle in a folder), verified."""
    folder = Path(category_or_folder)
    if not folder.is_dir():
        folder = (root or SHAPE_SPACE_DIR) / str(category_or_folder)
    manifest, tensors = load_bundle(folder, kind=KIND)
    if manifest.get("version") != VERSION:
        raise BundleError(f"{folder} holds shape space version {manifest.get('version')}, this app reads {VERSION}; rebuild it")
    try:
        cfg = ShapeSpaceConfig.from_json(manifest["config"])
        state = {f"{part}.{k}": v.float() for part in ("encoder", "decoder") for k, v in tensors[part].items()}
        net = build_module(lambda: ShapeSpace(cfg), state, str(folder))
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise_if_out_of_memory(exc)  # memory ran out: not a damaged file
        raise BundleError(
            f"the weights in {folder} do not fit the architecture its manifest describes: {str(exc)[:200]}"
        ) from None
    return ShapeSpaceModel(net, manifest)
