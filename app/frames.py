"""A scrubbed frame's mesh: the blended SDF grid (core.explore.scrub) meshed for display.

VTK's flying edges (``vtkFlyingEdges3D``) instead of scikit-image's marching cubes: the same
surface (edge-interpolated vertices on the same grid; the tests compare them) in about a fifth
of the time, 1.1 ms against 6.5 ms for a 65³ chair on one core; the vertex normals from the
faces (:func:`vertex_normals`). Runs on the frame worker, on
VTK objects of its own, never the viewport's. Exact shapes and exports keep
:func:`core.shapes.mesh.grid_mesh_with_normals`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkFiltersCore import vtkFlyingEdges3D

from core.shapes.mesh import grid_to_mesh


def frame_mesh(grid: np.ndarray, level: float = 0.0) -> trimesh.Trimesh:
    """The ``level`` surface of an SDF ``grid`` (negative inside) on [-0.5, 0.5]³, wound
    outward, with the SDF gradient as vertex normals; an empty mesh when the grid has no surface."""
    grid = np.asarray(grid, np.float32)
    if grid.ndim != 3 or min(grid.shape) < 2 or not (grid.min() < level < grid.max()):
        return grid_to_mesh(grid, level)  # its errors and its empty mesh
    image = vtkImageData()
    image.SetDimensions(*grid.shape)
    image.SetSpacing(*(1.0 / (n - 1) for n in grid.shape))
    image.SetOrigin(-0.5, -0.5, -0.5)
    # VTK runs x fastest: the Fortran order of grid[i, j, k] (i along x)
    values = np.ravel(grid, order="F")  # a copy, kept alive until the filter has run
    scalars = numpy_to_vtk(values, deep=False)
    image.GetPointData().SetScalars(scalars)
    surface = vtkFlyingEdges3D()
    surface.SetInputData(image)
    surface.SetValue(0, float(level))
    surface.ComputeNormalsOff()  # its gradient normals flip on thin sheets (a wing one voxel thick): ours below
    surface.ComputeScalarsOff()
    surface.Update()
    out = surface.GetOutput()
    if out.GetNumberOfPolys() == 0:
        return trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), process=False)  # a crossing without a cell
    vertices = vtk_to_numpy(out.GetPoints().GetData()).astype(np.float64)
    faces = vtk_to_numpy(out.GetPolys().GetConnectivityArray()).reshape(-1, 3).astype(np.int64)
    # flying edges winds its triangles down the scalar's gradient: for an SDF, into the shape.
    # Turned around: outward, as the viewport culls back faces
    faces = np.ascontiguousarray(faces[:, ::-1])
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mesh.vertex_normals = vertex_normals(vertices, faces)  # type: ignore[method-assign]
    return mesh


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit vertex normals: the sum of the adjoining faces' area-weighted normals (a quarter of
    the time trimesh's own takes on a 10k-face frame)."""
    v = vertices
    cross = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    normals = np.zeros_like(v)
    for corner in range(3):
        for axis in range(3):
            normals[:, axis] += np.bincount(faces[:, corner], weights=cross[:, axis], minlength=len(v))
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    out: np.ndarray = normals / np.maximum(length, 1e-12)
    return out


class _Prebuilt:
    """A mesh's display data made ahead (on a worker), kept in its metadata; copies of the
    mesh share it (the viewport only copies from it)."""

    def __init__(self, normals: bool, data: Any) -> None:
        self.normals = normals
        self.data = data

    def __deepcopy__(self, _memo: dict) -> _Prebuilt:
        return self


def prebuild(mesh: trimesh.Trimesh, normals: bool = True) -> trimesh.Trimesh:
    """Make ``mesh``'s display data now (a worker's turn, not the GUI's): :func:`to_polydata` then only hands it over."""
    mesh.metadata["display"] = _Prebuilt(normals, _polydata(mesh, normals))
    return mesh


def to_polydata(mesh: trimesh.Trimesh, normals: bool = False) -> Any:
    """A trimesh as PolyData for the viewport; ``normals`` adds its vertex normals (computed on
    the worker by :func:`app.jobs.display_ready`, cached by trimesh) for smooth shading. What
    :func:`prebuild` made is used as it is."""
    made = mesh.metadata.get("display")
    if isinstance(made, _Prebuilt) and made.normals == normals:
        return made.data
    return _polydata(mesh, normals)


def _polydata(mesh: trimesh.Trimesh, normals: bool) -> Any:
    import pyvista as pv

    faces = np.asarray(mesh.faces, dtype=np.int64)
    cells = np.hstack([np.full((len(faces), 1), 3, dtype=np.int64), faces]).ravel()
    data = pv.PolyData(np.asarray(mesh.vertices, dtype=np.float32), cells)
    if normals and hasattr(mesh, "vertex_normals"):
        data.point_data["Normals"] = np.asarray(mesh.vertex_normals, dtype=np.float32)
        data.GetPointData().SetActiveNormals("Normals")
    return data
