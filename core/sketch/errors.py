"""Warnings of the sketch renderer: bad input gives a blank sketch and a warning, never a crash.

A batch of thousands of training sketches must not die on one empty or broken mesh, so
the renderer returns a blank (all paper) image and warns with one of these classes;
callers that want to stop on them can turn them into errors with ``warnings.simplefilter``.
"""

from __future__ import annotations


class SketchWarning(UserWarning):
    """Something about the input was off; the sketch was still drawn from what was usable."""


class EmptySketchWarning(SketchWarning):
    """Nothing to draw (no faces, no surface in the SDF grid, nothing in view): the sketch is blank."""
