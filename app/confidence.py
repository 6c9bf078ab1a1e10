"""The confidence figure of a start, in the status bar: how far to trust this exploration.

The engine's :class:`core.explore.confidence.Confidence` says whether the input lies
within what the shape space can represent (the paper's third limitation); this label shows
its level and figure, coloured, with the engine's sentence and the measures behind it in
the tooltip.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from PySide6.QtWidgets import QLabel, QWidget

if TYPE_CHECKING:
    import trimesh

    from core.explore.confidence import Confidence

LEVEL_COLOURS = {"high": "#2e7d32", "medium": "#b26a00", "low": "#c62828"}
EXPLANATION = (
    "How far to trust this exploration. It compares how closely the model rebuilds the "
    "input (overlap of its reconstruction with the input, against the model's own test "
    "shapes) and how far the input's sketch lies from the training sketches (against how "
    "far training sketches lie from each other). Low: the shape is outside what the model "
    "has learnt, and results may not follow your edit."
)


def confidence_text(conf: Confidence | None) -> tuple[str, str]:
    """The label's text (rich text) and tooltip for a confidence figure (or None: empty)."""
    if conf is None:
        return "", ""
    colour = LEVEL_COLOURS.get(conf.level, "#555555")
    text = f'Confidence: <b style="color:{colour}">{conf.level}</b> ({conf.value:.2f})'
    cal = conf.calibration
    lines = [
        conf.message,
        "",
        *(
            [f"Fit of the start to the input: {conf.start_iou:.0%} overlap (results are your shape with the change)"]
            if conf.start_iou is not None
            else []
        ),
        *([f"Loose pieces in the fit the input lacks: {conf.extra_pieces}"] if conf.extra_pieces else []),
        f"Model's own reconstruction: {conf.reconstruction_iou:.0%} overlap (its test shapes: {cal.iou_typical:.0%} on average)",
        f"Distance of the sketch code to the training codes: {conf.code_distance:.2f} "
        f"(training shapes: {cal.distance_median:.2f} typically, {cal.distance_edge:.2f} at most for 95%)",
        "",
        EXPLANATION,
    ]
    return text, "\n".join(lines).strip()


def orientation_note(mesh: trimesh.Trimesh | None) -> str:
    """How a loaded mesh was stood up and turned, from its metadata (empty for other inputs)."""
    meta = mesh.metadata if mesh is not None else {}
    parts = []
    if "up" in meta:
        parts.append(f"loaded with {str(meta['up']).upper().replace('-', '−')} up")
    if meta.get("turns"):
        how = "as you chose" if meta.get("facing_fixed") else "to face the model's front"
        parts.append(f"turned {90 * int(meta['turns'])}° about the up axis {how}")
    if meta.get("turn_doubt") is not None:
        parts.append(f"it may face {90 * int(meta['turn_doubt'])}° instead (View ▸ Try the other facing)")
    return ("Input " + ", ".join(parts) + ".") if parts else ""


FITTING_TEXT = "Confidence: fitting your shape…"


class ConfidenceLabel(QLabel):
    """Status-bar label: "Confidence: high (0.86)", coloured by level, with a tooltip."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("confidenceLabel")
        self.conf: Confidence | None = None
        self.fitting = False  # the start's fit runs: no figure yet
        self.set_confidence(None)

    def set_confidence(self, conf: Confidence | None, mesh: trimesh.Trimesh | None = None) -> None:
        self.conf, self.fitting = conf, False
        text, tip = confidence_text(conf)
        note = orientation_note(mesh) if conf is not None else ""
        self.setText(text)
        self.setToolTip(f"{tip}\n\n{note}".strip() if note else tip)
        self.setVisible(bool(text))

    def set_fitting(self) -> None:
        """While the start's fit runs: no figure yet (one read before the fit would be too low)."""
        self.conf, self.fitting = None, True
        self.setText(f'<span style="color:#6b6b6b">{FITTING_TEXT}</span>')
        self.setToolTip("The model is fitting itself to your shape; how far to trust the results shows when it is done.")
        self.setVisible(True)

    def plain_text(self) -> str:
        """The label's text without markup (for tests and screen readers)."""
        if self.conf is None:
            return FITTING_TEXT if self.fitting and self.isVisible() else ""
        return f"Confidence: {self.conf.level} ({self.conf.value:.2f})"
