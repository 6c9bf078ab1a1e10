"""Scrubbing α: the trajectory's grids decoded ahead of the hand, and frames blended between them.

An exact preview at α (``Explorer.mesh_at``) decodes and composes a 65³ grid: about 50 ms
on one core, three frames at 60 fps. Once a direction is set, the app decodes the exact
grids at the α of a lattice (every ``spacing`` over the mode's range) in the background,
those nearest the slider's α first (:meth:`TrajectoryGrids.next_alpha`). A frame between two
decoded α blends their SDF grids linearly and meshes the blend (:meth:`TrajectoryGrids.mesh`):
a lerp and marching cubes, no decoder. When the hand stops the exact decode replaces it, and
exports always use the exact one.

Once every lattice grid is decoded, the background goes on with the exact decodes of the frames
between lattice points (:meth:`FrameLattice.next_exact`), nearest the hand first: the slider's
positions are the frames' α (:data:`FRAME_STEP`), so where the hand settles, the exact shape is
usually there already (a lookup, not a 130 ms decode and compose).

The blend is not the decode: the SDF along the trajectory is not linear in α, and material
appears between two lattice points at an α of its own. ``scripts/bench/bench_scrub.py``
measures how far a blend is from the exact decode halfway between lattice points, the worst
place (IoU of the inside, Chamfer of the meshes), and chose the spacing (:data:`SPACING`).
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from core.shapes.mesh import grid_mesh_with_normals

if TYPE_CHECKING:  # trimesh (and scipy with it) is imported where used: the window opens sooner
    import trimesh

# the lattice step in α. A blend against the exact decode halfway between lattice points, the
# worst place (scripts/bench/bench_scrub.py: 4 demo shapes x 3 directions per category, an
# addition, a removal and a sketch edit), mean IoU chair / table / airplane / car:
#   0.0625: 0.996 / 0.987 / 0.995 / 0.999    0.125: 0.993 / 0.971 / 0.990 / 0.998
#   0.25:   0.984 / 0.942 / 0.980 / 0.995
# 0.125 clears the 0.97 bar by 0.001 on tables (whose legs and stretchers appear at an α of
# their own); 0.0625 by 0.017, for 49 grids of an attribute's range (54 MB, 2-4 s of the engine's
# core in the background, nearest the hand first)
SPACING = 0.0625
# frames meshed ahead per lattice step (FrameLattice): a drag's frame is the one meshed nearest
# the hand's α, at most an eighth of SPACING away (0.0078 in α)
FRAME_STEPS = 4
# the α between two frames: the slider's step (app.slider), so that a drag's frames are at the
# hand's own α and the exact frames ahead are the shapes the hand can settle on
FRAME_STEP = SPACING / FRAME_STEPS
# the most a trajectory's frames meshed ahead may hold (their vertices, faces and normals, and as
# much again for their display data): a 65³ frame of a demo chair is about 0.4 MB, so 193 frames
# of an attribute's range fit many times over; a real mesh's busier frames stop at this, the
# frames nearest the hand meshed first
FRAME_BUDGET_BYTES = 256 * 2**20


def lattice(lo: float, hi: float, spacing: float = SPACING) -> np.ndarray:
    """The α decoded ahead over ``[lo, hi]``: every ``spacing`` from ``lo``, and ``hi`` itself."""
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ValueError(f"an α range needs finite lo < hi, got ({lo}, {hi})")
    if not spacing > 0:
        raise ValueError(f"the lattice spacing must be positive, got {spacing}")
    n = int(np.floor((hi - lo) / spacing + 1e-9))
    points: np.ndarray = lo + spacing * np.arange(n + 1, dtype=np.float64)
    if hi - points[-1] > 1e-9:
        points = np.append(points, hi)
    return points


def blend_grids(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """(1 − t) · a + t · b, float32 (SDF grids on the same nodes)."""
    out: np.ndarray = np.multiply(b, np.float32(t), dtype=np.float32)
    out += np.multiply(a, np.float32(1.0 - t), dtype=np.float32)
    return out


class TrajectoryGrids:
    """The exact grids of one trajectory (one start, one direction) at the α of a lattice.

    Thread-safe: the engine's worker puts grids, the frame worker blends them. Closed when the
    direction (or the start, or what a result is) changes: nothing is put or blended after.
    """

    def __init__(self, lo: float, hi: float, spacing: float = SPACING) -> None:
        self.alphas = lattice(lo, hi, spacing)
        self.spacing = float(spacing)
        self._grids: dict[int, np.ndarray] = {}
        self._meta: dict[int, dict[str, Any]] = {}  # what the decode said of each grid (pieces dropped, ...)
        self._lock = threading.Lock()
        self._closed = threading.Event()

    # --- the background decode ------------------------------------------------------------

    def next_alpha(self, focus: float) -> float | None:
        """The lattice α nearest ``focus`` not decoded yet (None: all are, or closed)."""
        if self.closed:
            return None
        with self._lock:
            missing = [i for i in range(len(self.alphas)) if i not in self._grids]
        if not missing:
            return None
        nearest = min(missing, key=lambda i: (abs(self.alphas[i] - focus), i))
        return float(self.alphas[nearest])

    def put(self, alpha: float, grid: np.ndarray, meta: Mapping[str, Any] | None = None) -> bool:
        """Keep the exact ``grid`` at lattice point ``alpha`` and what its decode said of it
        (``meta``: the exact mesh's metadata, e.g. the loose pieces dropped); False when closed
        or not a lattice point."""
        i = self._index(alpha)
        if i is None or self.closed:
            return False
        grid = np.asarray(grid, np.float32)
        with self._lock:
            if self._grids and grid.shape != next(iter(self._grids.values())).shape:
                raise ValueError(f"a grid of shape {grid.shape} among grids of another shape")
            self._grids[i] = grid
            self._meta[i] = dict(meta or {})
        return True

    def meta(self, alpha: float) -> dict[str, Any] | None:
        """What the decode said of the grid at lattice point ``alpha`` (None: not a decoded lattice point)."""
        i = self._index(alpha)
        with self._lock:
            found = None if i is None else self._meta.get(i)
        return None if found is None else dict(found)

    def close(self) -> None:
        """The trajectory is no longer the one shown: stop decoding ahead and blending."""
        self._closed.set()
        with self._lock:
            self._grids.clear()
            self._meta.clear()

    @property
    def closed(self) -> bool:
        return self._closed.is_set()

    def decoded(self) -> int:
        with self._lock:
            return len(self._grids)

    def complete(self) -> bool:
        return self.decoded() == len(self.alphas)

    def decoded_mask(self) -> np.ndarray:
        """Which lattice points are decoded, (len(alphas),) bool."""
        mask = np.zeros(len(self.alphas), bool)
        with self._lock:
            mask[list(self._grids)] = True
        return mask

    def nbytes(self) -> int:
        with self._lock:
            return sum(g.nbytes for g in self._grids.values())

    # --- frames ----------------------------------------------------------------------------

    def bracket(self, alpha: float) -> tuple[int, int, float] | None:
        """The lattice points around ``alpha`` and the blend weight of the upper one, if both are
        decoded (None: not yet, outside the range, or closed). A lattice point blends with itself."""
        if self.closed or not np.isfinite(alpha):
            return None
        a = self.alphas
        if alpha < a[0] - 1e-9 or alpha > a[-1] + 1e-9:
            return None
        hit = self._index(alpha)
        if hit is not None:
            lower = upper = hit
            t = 0.0
        else:
            upper = int(np.searchsorted(a, alpha))
            lower = upper - 1
            t = float((alpha - a[lower]) / (a[upper] - a[lower]))
        with self._lock:
            if lower not in self._grids or upper not in self._grids:
                return None
        return lower, upper, t

    def blend(self, alpha: float) -> np.ndarray | None:
        """The grid at ``alpha`` blended from the two decoded lattice grids around it (None: they are not both decoded)."""
        found = self.bracket(alpha)
        if found is None:
            return None
        lower, upper, t = found
        with self._lock:
            a, b = self._grids.get(lower), self._grids.get(upper)
        if a is None or b is None:  # closed meanwhile
            return None
        return a.copy() if lower == upper else blend_grids(a, b, t)

    def mesh(self, alpha: float) -> trimesh.Trimesh | None:
        """The blended grid at ``alpha`` meshed (with the SDF gradient as normals), its
        :meth:`frame_meta` in its metadata; None as :meth:`blend`."""
        grid = self.blend(alpha)
        if grid is None:
            return None
        mesh = grid_mesh_with_normals(grid)
        mesh.metadata.update(self.frame_meta(alpha))
        return mesh

    def frame_meta(self, alpha: float) -> dict[str, Any]:
        """The metadata of the frame blended at ``alpha``: ``blended`` True between lattice points;
        at a decoded lattice point the blend is the exact grid, and the metadata its decode's."""
        meta = self.meta(alpha)
        return {"blended": True} if meta is None else {**meta, "blended": False}

    def _index(self, alpha: float) -> int | None:
        """The index of the lattice point at ``alpha`` (within a millionth of the spacing), else None."""
        return _index_of(self.alphas, alpha, 1e-6 * self.spacing)


class FrameLattice:
    """Frames meshed ahead of the hand: the blends of a :class:`TrajectoryGrids` at every
    ``1 / steps`` of its spacing, so that a drag's frame is a lookup (:meth:`nearest`), not a
    blend and marching cubes while the hand waits.

    Thread-safe, as the grids are: the frame worker puts meshes, the GUI thread looks them up.
    Closed with its grids: nothing is put or found after.
    """

    def __init__(self, grids: TrajectoryGrids, steps: int = FRAME_STEPS, budget: int = FRAME_BUDGET_BYTES) -> None:
        if steps < 1:
            raise ValueError(f"a frame lattice needs at least one frame per lattice step, got {steps}")
        self.grids = grids
        self.step = grids.spacing / steps
        self.alphas = lattice(float(grids.alphas[0]), float(grids.alphas[-1]), self.step)
        # each frame's two lattice neighbours (one, twice, on a lattice point)
        upper = np.clip(np.searchsorted(grids.alphas, self.alphas - 1e-9 * grids.spacing), 0, len(grids.alphas) - 1)
        on_point = np.abs(grids.alphas[upper] - self.alphas) <= 1e-6 * grids.spacing
        self._neighbours = (np.where(on_point, upper, upper - 1), upper)
        self.on_point = on_point  # frames at a lattice point: their blend is the exact grid
        self._frames: dict[int, trimesh.Trimesh] = {}
        self._exact: set[int] = set()  # frames whose mesh is the exact decode at their α
        self._lock = threading.Lock()
        self.budget = int(budget)
        self._bytes = 0

    @property
    def closed(self) -> bool:
        return self.grids.closed

    def nbytes(self) -> int:
        """What the frames meshed so far hold, as :data:`FRAME_BUDGET_BYTES` counts it."""
        with self._lock:
            return self._bytes

    def full(self) -> bool:
        """Whether the frames meshed so far have used up the budget (no more are meshed)."""
        return self.nbytes() >= self.budget

    def next_alpha(self, focus: float, within: float | None = None) -> float | None:
        """The frame α nearest ``focus`` not meshed yet whose two grids are decoded, and no farther
        than ``within`` from it if given (None: none, or the budget is used up)."""
        if self.closed or self.full():
            return None
        decoded = self.grids.decoded_mask()
        lower, upper = self._neighbours
        ready = decoded[lower] & decoded[upper]
        if within is not None:
            ready &= np.abs(self.alphas - focus) <= within + 1e-9
        with self._lock:
            ready[list(self._frames)] = False
        if not ready.any():
            return None
        distance = np.where(ready, np.abs(self.alphas - focus), np.inf)
        return float(self.alphas[int(np.argmin(distance))])  # the first of a tie: the lower

    def next_exact(self, focus: float) -> float | None:
        """The frame α between lattice points nearest ``focus`` whose frame is not the exact decode
        yet (None: all are, or closed): what the background decodes once every lattice grid is (a
        frame at a lattice point is exact as it is meshed). With the budget used up, only frames
        meshed already are made exact (replaced, not added)."""
        if self.closed:
            return None
        full = self.full()
        missing = ~self.on_point
        with self._lock:
            missing[list(self._exact)] = False
            if full:
                meshed = np.zeros(len(self.alphas), bool)
                meshed[list(self._frames)] = True
                missing &= meshed
        if not missing.any():
            return None
        distance = np.where(missing, np.abs(self.alphas - focus), np.inf)
        return float(self.alphas[int(np.argmin(distance))])

    def put(self, alpha: float, mesh: trimesh.Trimesh, exact: bool | None = None) -> bool:
        """Keep the frame meshed at frame α ``alpha``; ``exact``: whether it is the exact decode
        there (default: what its metadata says, ``blended``). An exact frame replaces a blended
        one, never the other way round. False when not kept: closed, not a frame α, or a blend
        where the exact frame is."""
        i = _index_of(self.alphas, alpha, 1e-9)
        if i is None or self.closed:
            return False
        if exact is None:
            exact = not getattr(mesh, "metadata", {}).get("blended", True)
        with self._lock:
            if i in self._exact and not exact:
                return False
            old = self._frames.get(i)
            self._bytes += _frame_bytes(mesh) - (0 if old is None else _frame_bytes(old))
            self._frames[i] = mesh
            if exact:
                self._exact.add(i)
        return True

    def exact(self) -> int:
        """How many frames are the exact decode at their α."""
        with self._lock:
            return len(self._exact)

    def exact_complete(self) -> bool:
        """Whether every frame is the exact decode at its α."""
        return self.exact() == len(self.alphas)

    def nearest(self, alpha: float) -> tuple[float, trimesh.Trimesh] | None:
        """The frame α nearest ``alpha`` and its mesh, if it is meshed (None: not yet, outside
        the range by more than half a frame step, or closed)."""
        if self.closed or not np.isfinite(alpha):
            return None
        i = int(np.argmin(np.abs(self.alphas - alpha)))
        if abs(self.alphas[i] - alpha) > 0.5 * self.step + 1e-9:
            return None
        with self._lock:
            mesh = self._frames.get(i)
        return None if mesh is None else (float(self.alphas[i]), mesh)

    def exact_at(self, alpha: float) -> trimesh.Trimesh | None:
        """The exact frame at frame α ``alpha`` (within a millionth of a frame step), if there is one."""
        if self.closed:
            return None
        i = _index_of(self.alphas, alpha, 1e-6 * self.step)
        with self._lock:
            return self._frames.get(i) if i is not None and i in self._exact else None

    def meshed(self) -> int:
        with self._lock:
            return len(self._frames)

    def complete(self) -> bool:
        return self.meshed() == len(self.alphas)


def _index_of(alphas: np.ndarray, alpha: float, tolerance: float) -> int | None:
    """The index of the entry of ``alphas`` within ``tolerance`` of ``alpha``, else None."""
    if not np.isfinite(alpha):
        return None
    i = int(np.argmin(np.abs(alphas - alpha)))
    return i if abs(alphas[i] - alpha) <= tolerance else None


def _frame_bytes(mesh: trimesh.Trimesh) -> int:
    """A frame's arrays (vertices, faces, normals), twice: its display data holds as much again."""
    arrays = (getattr(mesh, name, None) for name in ("vertices", "faces", "vertex_normals"))
    return 2 * sum(int(np.asarray(a).nbytes) for a in arrays if a is not None)
