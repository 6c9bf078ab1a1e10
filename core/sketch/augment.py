"""Make rendered sketches look hand-drawn, for training the vision-language model on them.

Users draw with a wobbly hand: lines waver, thicken and thin, break, get partly erased,
and stray marks stay on the canvas. Training E_I's mapper only on perfect renderer
lines would leave a user's edit far from every training code, so training sketches go
through :func:`hand_drawn`, deterministic by seed.

Method: the strokes are thinned to centre lines, turned into a distance field, sampled
on a 2x grid through a warp (slight rotation and scale, plus a smooth random displacement field), and
redrawn with a pen whose radius varies smoothly along the page around the style's
width (so the mean width stays ``SketchStyle.line_width_px``); then small gaps,
partial erasures and short stray strokes are added. Float work is numpy elementwise
arithmetic in a fixed order (no OpenCV float kernels, whose SIMD paths differ between
CPUs), so a seed gives the same pixels on every machine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from core.sketch.measure import ink_mask
from core.sketch.style import DEFAULT_STYLE, SketchStyle

GRID = 2  # strokes are redrawn on a grid this much finer, then box-filtered down
SEED_SALT = 0xD2A3  # keeps this generator's stream apart from other users of the same seed
STRAY_POINTS = 12  # polyline vertices of a stray stroke


@dataclass(frozen=True)
class HandDrawn:
    """Strength of each effect at ``strength=1``; lengths in pixels of a 256-px sketch."""

    width_jitter: float = 0.3  # relative amplitude of the pen radius' smooth variation
    width_jitter_clip: float = 2.0  # the variation's noise is clipped at this many amplitudes
    width_scale_px: float = 20.0  # distance over which the width changes
    wobble_px: float = 1.3  # amplitude of the smooth displacement
    wobble_scale_px: float = 48.0  # its wavelength
    rotate_deg: float = 3.0  # largest rotation
    scale: float = 0.04  # largest relative scale change
    shift_px: float = 3.0  # largest translation
    gaps_per_100px: float = 0.5  # breaks per 100 px of line
    gap_px: float = 3.5  # length of a break
    erasures: float = 1.5  # mean number of partly erased patches
    erase_radius_px: tuple[float, float] = (4.5, 9.0)  # radius range of an erased patch
    erase_grain: float = 1 / 3  # the patch's surviving ink varies over this share of its radius
    strays: float = 1.5  # mean number of stray strokes
    stray_length_px: tuple[float, float] = (6.0, 24.0)
    stray_bend_rad: float = 0.8  # largest turn along a stray stroke


HAND_DRAWN = HandDrawn()


def _rng(rng_or_seed) -> np.random.Generator:
    if isinstance(rng_or_seed, np.random.Generator):
        return rng_or_seed
    if isinstance(rng_or_seed, (int, np.integer)) and not isinstance(rng_or_seed, bool):
        return np.random.default_rng([int(rng_or_seed), SEED_SALT])
    raise TypeError(f"rng_or_seed must be an int seed or a numpy Generator, got {type(rng_or_seed).__name__}")


def _cubic_taps(n_out: int, n_coarse: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Indices and Catmull-Rom weights of the 4 coarse samples behind each output sample."""
    pos = 1.0 + (np.arange(n_out) + 0.5) * ((n_coarse - 3) / n_out)
    i = np.floor(pos).astype(np.int64)
    t = pos - i
    t2, t3 = t * t, t * t * t
    weights = [(-t3 + 2 * t2 - t) / 2, (3 * t3 - 5 * t2 + 2) / 2, (-3 * t3 + 4 * t2 + t) / 2, (t3 - t2) / 2]
    return [np.clip(i + k - 1, 0, n_coarse - 1) for k in range(4)], weights


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], scale_px: float) -> np.ndarray:
    """Zero-mean, unit-ish amplitude random field varying over ``scale_px`` pixels.

    Cubic interpolation of coarse Gaussian noise, written as explicit four-term sums
    (not OpenCV's resize, whose SIMD paths may round differently on other CPUs), so the
    same seed gives the same field everywhere.
    """
    h, w = shape
    gh, gw = math.ceil(h / scale_px) + 4, math.ceil(w / scale_px) + 4
    coarse = rng.standard_normal((gh, gw))
    (cx, wx), (cy, wy) = _cubic_taps(w, gw), _cubic_taps(h, gh)
    rows = coarse[:, cx[0]] * wx[0] + coarse[:, cx[1]] * wx[1] + coarse[:, cx[2]] * wx[2] + coarse[:, cx[3]] * wx[3]
    return (
        rows[cy[0]] * wy[0][:, None] + rows[cy[1]] * wy[1][:, None] + rows[cy[2]] * wy[2][:, None] + rows[cy[3]] * wy[3][:, None]
    )


def _bilinear(field: np.ndarray, x: np.ndarray, y: np.ndarray, outside: float) -> np.ndarray:
    """``field`` sampled at pixel coordinates (x, y), ``outside`` beyond its border."""
    h, w = field.shape
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    padded = np.pad(field, 1, constant_values=outside)  # index -1 and w land on the pad
    xi = np.clip(x0 + 1, 0, w)
    yi = np.clip(y0 + 1, 0, h)
    a, b = padded[yi, xi], padded[yi, xi + 1]
    c, d = padded[yi + 1, xi], padded[yi + 1, xi + 1]
    top = a + (b - a) * fx
    bottom = c + (d - c) * fx
    out = top + (bottom - top) * fy
    far = (x < -1) | (y < -1) | (x > w) | (y > h)
    out[far] = outside
    return out


def _box_down(fine: np.ndarray, factor: int) -> np.ndarray:
    """Mean over factor x factor blocks, summed in a fixed order."""
    total = np.zeros((fine.shape[0] // factor, fine.shape[1] // factor))
    for dy in range(factor):
        for dx in range(factor):
            total += fine[dy::factor, dx::factor]
    return total / (factor * factor)


def hand_drawn(
    sketch: np.ndarray,
    rng_or_seed,
    strength: float = 1.0,
    style: SketchStyle = DEFAULT_STYLE,
    params: HandDrawn = HAND_DRAWN,
) -> np.ndarray:
    """A hand-drawn-looking copy of ``sketch`` (2D uint8, ink on paper); same seed, same pixels.

    ``strength`` scales every effect (0 returns the sketch unchanged, 1 is typical of
    a quick hand sketch, 2 a sloppy one).
    """
    from scipy import ndimage

    img = np.asarray(sketch)
    if img.ndim != 2:
        raise ValueError(f"hand_drawn takes a 2D grey sketch, got shape {img.shape}")
    rng = _rng(rng_or_seed)
    strength = float(strength)
    if strength < 0:
        raise ValueError(f"strength must be >= 0, got {strength}")
    ink = ink_mask(img, style)
    if strength == 0 or not ink.any():
        return img.astype(np.uint8).copy()
    h, w = ink.shape
    unit = style.scaled(min(h, w))  # px per 256-px pixel
    fh, fw = h * GRID, w * GRID
    p = params

    # Centre lines -> distance field (in sketch pixels, exact at pixel centres).
    skeleton = cv2.ximgproc.thinning(ink.astype(np.uint8) * 255) > 0
    dist = ndimage.distance_transform_edt(~skeleton)

    # Warp, on a grid GRID times finer: fine pixel (x, y) reads the distance field at
    # A (x, y) / GRID + t + wobble(x, y). Reading half a sketch pixel up-left makes an
    # even pen width straddle pixel rows, as the renderer's pen does.
    angle = math.radians(rng.uniform(-1, 1) * p.rotate_deg * strength)
    zoom = 1.0 + rng.uniform(-1, 1) * p.scale * strength
    shift = rng.uniform(-1, 1, size=2) * p.shift_px * unit * strength
    c, s = math.cos(angle) / zoom, math.sin(angle) / zoom
    yy, xx = np.mgrid[0:fh, 0:fw].astype(np.float64)
    xx = (xx + 0.5) / GRID - 0.5 * (1 + 1.0 / GRID)  # fine pixel centre, in sketch pixels, minus half
    yy = (yy + 0.5) / GRID - 0.5 * (1 + 1.0 / GRID)
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    amp = p.wobble_px * unit * strength
    wob = p.wobble_scale_px * unit * GRID
    map_x = c * (xx - cx) - s * (yy - cy) + cx + shift[0] + amp * _smooth_noise(rng, (fh, fw), wob)
    map_y = s * (xx - cx) + c * (yy - cy) + cy + shift[1] + amp * _smooth_noise(rng, (fh, fw), wob)
    warped = _bilinear(dist, map_x, map_y, outside=float(h + w))

    # Pen of varying width around the style's: the band d <= r, with a one-fine-pixel soft edge.
    radius = style.line_width_px * unit / 2.0
    noise = _smooth_noise(rng, (fh, fw), p.width_scale_px * unit * GRID)
    jitter = 1.0 + p.width_jitter * strength * np.clip(noise, -p.width_jitter_clip, p.width_jitter_clip)
    coverage = np.clip((radius * jitter - warped) * GRID + 0.5, 0.0, 1.0)
    out_ink = _box_down(coverage, GRID) >= 0.5

    # Breaks and partial erasures.
    line_px = float(np.count_nonzero(skeleton))
    n_gaps = rng.poisson(p.gaps_per_100px * strength * line_px / (100.0 * unit))
    ys, xs = np.nonzero(out_ink)
    erase = np.zeros((h, w), np.uint8)
    if len(ys):
        for i in rng.integers(0, len(ys), size=n_gaps):
            cv2.circle(erase, (int(xs[i]), int(ys[i])), max(1, round(p.gap_px * unit / 2)), 1, -1)
        for _ in range(rng.poisson(p.erasures * strength)):
            i = int(rng.integers(0, len(ys)))
            r = rng.uniform(*p.erase_radius_px) * unit
            blob = np.zeros((h, w), np.uint8)
            cv2.circle(blob, (int(xs[i]), int(ys[i])), round(r), 1, -1)
            # Partial: inside the patch, ink survives where a finer noise is high.
            keep = _smooth_noise(rng, (h, w), max(GRID, r * p.erase_grain)) > 0
            erase |= blob & ~keep
    out_ink &= erase == 0

    # Stray strokes: short, gently curved, starting near existing ink.
    canvas = out_ink.astype(np.uint8)
    thickness = max(1, round(style.line_width_px * unit))
    if len(ys):
        for _ in range(rng.poisson(p.strays * strength)):
            i = int(rng.integers(0, len(ys)))
            length = rng.uniform(*p.stray_length_px) * unit
            heading = rng.uniform(0, 2 * math.pi)
            bend = rng.uniform(-1, 1) * p.stray_bend_rad
            t = np.linspace(0.0, 1.0, STRAY_POINTS)
            ang = heading + bend * t
            steps = np.stack([np.cos(ang), np.sin(ang)], axis=1) * (length / len(t))
            pts = np.array([xs[i], ys[i]], np.float64) + np.cumsum(steps, axis=0)
            cv2.polylines(canvas, [np.rint(pts).astype(np.int32).reshape(-1, 1, 2)], False, 1, thickness)
    return np.where(canvas > 0, np.uint8(style.ink), np.uint8(style.paper)).astype(np.uint8)
