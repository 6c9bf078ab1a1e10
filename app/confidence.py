"""The confidence figure of a start, in the status bar: how far to trust this exploration.

The engine's :class:`core.explore.confidence.Confidence` says whether the input lies
within what the shape space can represent (the paper's third limitation); this label shows
its level and figure, coloured, with the engine's sentence and the measures behind it in
the tooltip. It takes any object with the same attributes (the tests' fake engine).
"""

from __future__ import annotations

from typing import Any

from PySide6.QtWidgets import QLabel, QWidget

LEVEL_COLOURS = {"high": "#2e7d32", "medium": "#b26a00", "low": "#c62828"}
EXPLANATION = (
    "How far to trust this exploration. It compares how closely the model rebuilds the "
    "input (overlap of its reconstruction with the input, against the model's own test "
    "shapes) and how far the input's sketch lies from the training sketches (against how "
    "far training sketches lie from each other). Low: the shape is outside what the model "
    "has learnt, and results may not follow your edit."
)


def confidence_text(conf: Any) -> tuple[str, str]:
    """The label's text (rich text) and tooltip for a confidence figure (or None: empty)."""
    if conf is None:
        return "", ""
    level = str(getattr(conf, "level", ""))
    value = float(getattr(conf, "value", 0.0))
    colour = LEVEL_COLOURS.get(level, "#555555")
    text = f'Confidence: <b style="color:{colour}">{level}</b> ({value:.2f})'
    lines = [str(getattr(conf, "message", "")), ""]
    iou = getattr(conf, "reconstruction_iou", None)
    cal = getattr(conf, "calibration", None)
    if iou is not None:
        typical = f" (the model's test shapes: {cal.iou_typical:.0%} on average)" if cal is not None else ""
        lines.append(f"Reconstruction overlap: {float(iou):.0%}{typical}")
    dist = getattr(conf, "code_distance", None)
    if dist is not None:
        typical = f" (training shapes: {cal.distance_median:.2f} typically, {cal.distance_edge:.2f} at most for 95%)" if cal is not None else ""
        lines.append(f"Distance of the sketch code to the training codes: {float(dist):.2f}{typical}")
    lines += ["", EXPLANATION]
    return text, "\n".join(lines).strip()


def orientation_note(mesh: Any) -> str:
    """How a loaded mesh was stood up and turned, from its metadata (empty for other inputs)."""
    meta = getattr(mesh, "metadata", None) or {}
    parts = []
    if "up" in meta:
        parts.append(f"loaded with {str(meta['up']).upper().replace('-', '−')} up")
    if meta.get("turns"):
        parts.append(f"turned {90 * int(meta['turns'])}° about the up axis to face the model's front")
    return ("Input " + ", ".join(parts) + ".") if parts else ""


class ConfidenceLabel(QLabel):
    """Status-bar label: "Confidence: high (0.86)", coloured by level, with a tooltip."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("confidenceLabel")
        self.conf: Any = None
        self.set_confidence(None)

    def set_confidence(self, conf: Any, mesh: Any = None) -> None:
        self.conf = conf
        text, tip = confidence_text(conf)
        note = orientation_note(mesh) if conf is not None else ""
        self.setText(text)
        self.setToolTip(f"{tip}\n\n{note}".strip() if note else tip)
        self.setVisible(bool(text))

    def plain_text(self) -> str:
        """The label's text without markup (for tests and screen readers)."""
        if self.conf is None:
            return ""
        return f"Confidence: {self.conf.level} ({float(self.conf.value):.2f})"
