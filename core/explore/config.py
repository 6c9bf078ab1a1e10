"""The engine's settings (:class:`ExploreConfig`), one set per Explorer."""

from __future__ import annotations

from dataclasses import dataclass, field

from core.explore.compose import ComposeConfig
from core.explore.confidence import ConfidenceConfig
from core.explore.fitting import FitConfig


@dataclass(frozen=True)
class ExploreConfig:
    sketch_size: int = 256
    co_opt_lr: float = 2e-4  # the paper's
    co_opt_iterations: int = 2000  # the paper's (an upper bound: it stops early once the loss stalls)
    # The loss stalls once it fell by less than co_opt_min_gain (a fraction) over the last
    # co_opt_window steps. It never stops falling altogether, but past that point the fit does
    # not change: on 12 held-out chairs IoU(D_S(F(c̃)), S) is 0.828 at 500 steps and 0.835
    # at 2,000 (tables 0.659 / 0.664), while c̃ keeps drifting from the sketch codes.
    co_opt_window: int = 100
    co_opt_min_gain: float = 0.10
    progress_every: int = 50
    # a demo shape of the bundle takes its c̃ from the bundle (core.explore.demo_starts) where its
    # c and z̄ match the record's: the same c̃ without the 1-3 s of co-optimizing it
    shipped_demo_starts: bool = True
    alpha_ranges: tuple[tuple[str, tuple[float, float]], ...] = (
        ("attribute", (-1.5, 1.5)),
        ("text", (0.0, 2.0)),
        ("sketch", (0.0, 2.0)),
    )
    default_alphas: tuple[tuple[str, float], ...] = (("attribute", 1.0), ("text", 1.0), ("sketch", 1.0))
    category_temperature: float = 0.02
    cache_size: int = 96
    # a mesh is turned about its up axis to face the shape space's front (+z), by the quarter turn
    # its layout says (core.shapes.facing: right on all 40 real meshes, where E_S's own rebuild got
    # 34); a runner-up within face_front_margin is a doubt the app offers
    face_front: bool = True
    face_front_margin: float = 0.1
    # automatic α picks the candidate whose rendered sketch is closest to I': "edit" (the drawing
    # judged where the edit acts, core.sketch.measure.edit_distance), "drawing" (the strokes over
    # the whole drawing, by drawing_distance) or "vl" (the paper's, cos of E_I; it rates sketches
    # that overshoot the edit as close). Among the candidates within auto_alpha_plateau of the least
    # distance it takes the largest α: the drawn part shown clearly, not on the threshold of
    # appearing. Chosen on 26 validation edits per category (chair/table/airplane/car success;
    # the best single α for every case: 0.962/0.846/0.923/0.962): edit with a 0.1 plateau
    # 0.962/0.923/0.923/0.962, gt_iou 0.881/0.821/0.900/0.962; drawing alone (the measure before)
    # 0.923/0.731/0.885/0.885, gt_iou 0.906/0.859/0.906/0.962.
    auto_alpha_measure: str = "edit"
    auto_alpha_plateau: float = 0.1
    # a text direction keeps to the span of the training sketch codes' top text_axes principal
    # axes (0: all of it). E_T(T') - E_T(T) also moves along axes sketch codes never vary on,
    # which F never saw. On 20 validation cases per category at α = 1, success 0.70/0.45/0.70/
    # 0.80 -> 0.70/0.60/0.75/0.80, IoU with the true edit 0.435/0.322/0.485/0.764 -> 0.467/0.320/
    # 0.525/0.818 (chair/table/airplane/car; 16, 32 or 64 axes gained less).
    text_axes: int = 8
    # a sketch edit changes the shape where the drawing changed: D_S reads F(c̃ + αΔ)'s features
    # on the voxels seen through the edited region (the changed strokes widened by
    # sketch_region_pad px and what they enclose) and F(c̃)'s elsewhere (core.explore.local). On 50
    # validation edits per category, IoU with the true edit at the automatic α 0.704/0.654/0.756/0.925
    # -> 0.830/0.763/0.844/0.948 (chair/table/airplane/car; tables at 4 px 0.766, 12 px 0.756, with
    # fewer additions shown: 0.72 and 0.76 against 0.84)
    local_sketch_edits: bool = True
    sketch_region_pad: int = 8
    confidence: ConfidenceConfig = field(default_factory=ConfidenceConfig)
    # results are the input with the trajectory's change composed on it (core.explore.compose),
    # from a start fitted to the input (core.explore.fitting); False: the paper's D_S(F(c̃ + αΔ))
    # decoded whole ("regenerate the whole shape", the bench's ours_global)
    compose: bool = True
    # an attribute edit changes the input only within its part's region (core.explore.part_prior); a
    # text edit within those of the attributes it moves most: within text_parts_share of the largest
    # SVM reading per unit α, if that reaches text_parts_min class gaps
    part_prior: bool = True
    text_parts_share: float = 0.5
    text_parts_min: float = 0.3
    composition: ComposeConfig = field(default_factory=ComposeConfig)
    fit: FitConfig = field(default_factory=FitConfig)


DEFAULT_CONFIG = ExploreConfig()  # the defaults, shared (the config is frozen)
