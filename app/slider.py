"""The alpha slider: how far to go along the direction, with live previews while dragging.

While the handle is dragged, every move asks for a *preview* mesh (the window's worker
computes only the latest one when it frees up); releasing it asks for the *final* mesh.
Arrow keys and clicks on the groove step alpha and ask for the final mesh once the keys
rest for ``final_delay_ms``.

The handle's positions are every ``step`` in α (1/64: 192 positions over an attribute's range
of 3): the frames scrubbing meshes ahead (:data:`core.explore.scrub.FRAME_STEP`), so that a
drag's frame is at the hand's own α and the shape the hand settles on is decoded ahead.
"""

from __future__ import annotations

from dataclasses import dataclass

from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QSlider, QWidget

from core.explore.scrub import FRAME_STEP


@dataclass(frozen=True)
class SliderConfig:
    step: float = FRAME_STEP  # α between two positions of the handle (the range is split into whole steps)
    single_step: int = 1  # arrow keys: one position
    page_step: int = 16  # Page Up/Down: a quarter in α
    final_delay_ms: int = 250


class AlphaSlider(QWidget):
    """A QSlider over ``[lo, hi]`` with a value label.

    Signals
    -------
    previewRequested(float)
        Alpha changed by the user; show something quick.
    finalRequested(float)
        The user settled on this alpha; show the full-resolution shape.
    """

    previewRequested = Signal(float)
    finalRequested = Signal(float)

    def __init__(self, config: SliderConfig | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.config = config or SliderConfig()
        self._lo, self._hi = 0.0, 1.0
        self._steps = self._steps_over(self._lo, self._hi)
        layout = QHBoxLayout(self)
        layout.setContentsMargins(4, 0, 4, 0)
        self.caption = QLabel("α")
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setObjectName("alphaSlider")
        self.slider.setRange(0, self._steps)
        self.slider.setSingleStep(self.config.single_step)
        self.slider.setPageStep(self.config.page_step)
        self.slider.setTracking(True)
        self.slider.setToolTip("How far to move along the direction (arrow keys step it)")
        self.lo_label, self.hi_label = QLabel(), QLabel()
        self.value_label = QLabel()
        self.value_label.setObjectName("alphaValue")
        self.value_label.setMinimumWidth(70)
        for w in (self.caption, self.lo_label, self.slider, self.hi_label, self.value_label):
            layout.addWidget(w, 1 if w is self.slider else 0)
        self._final_timer = QTimer(self)
        self._final_timer.setSingleShot(True)
        self._final_timer.setInterval(self.config.final_delay_ms)
        self._final_timer.timeout.connect(lambda: self.finalRequested.emit(self.alpha()))
        self.slider.valueChanged.connect(self._value_changed)
        self.slider.sliderReleased.connect(self._released)
        self._update_labels()

    def range(self) -> tuple[float, float]:
        return self._lo, self._hi

    def set_range(self, lo: float, hi: float) -> None:
        """New bounds; the alpha is kept (clamped, on the nearest position) without asking for a mesh."""
        if not hi > lo:
            raise ValueError(f"the alpha range needs lo < hi, got ({lo}, {hi})")
        alpha = self.alpha()
        self._lo, self._hi = float(lo), float(hi)
        self._steps = self._steps_over(self._lo, self._hi)
        self.slider.blockSignals(True)
        try:
            self.slider.setRange(0, self._steps)
        finally:
            self.slider.blockSignals(False)
        self.set_alpha(min(max(alpha, self._lo), self._hi))

    @property
    def steps(self) -> int:
        """The handle's positions past the first over the range (0 .. steps)."""
        return self._steps

    def _steps_over(self, lo: float, hi: float) -> int:
        return max(1, round((hi - lo) / self.config.step))

    def alpha(self) -> float:
        return self.alpha_at(self.slider.value())

    def alpha_at(self, position: int) -> float:
        """The α of handle position ``position`` (0 .. :attr:`steps`)."""
        return self._lo + (self._hi - self._lo) * position / self._steps

    def position_of(self, alpha: float) -> int:
        t = (float(alpha) - self._lo) / (self._hi - self._lo)
        return round(min(max(t, 0.0), 1.0) * self._steps)

    def set_alpha(self, alpha: float, notify: bool = False) -> None:
        """Move the handle; ``notify`` also asks for the final mesh there."""
        self._final_timer.stop()
        self.slider.blockSignals(True)
        try:
            self.slider.setValue(self.position_of(alpha))
        finally:
            self.slider.blockSignals(False)
        self._update_labels()
        if notify:
            self.finalRequested.emit(self.alpha())

    def is_dragging(self) -> bool:
        return self.slider.isSliderDown()

    def _value_changed(self, _value: int) -> None:
        self._update_labels()
        self.previewRequested.emit(self.alpha())
        if not self.slider.isSliderDown():
            self._final_timer.start()

    def _released(self) -> None:
        self._final_timer.stop()
        self.finalRequested.emit(self.alpha())

    def _update_labels(self) -> None:
        self.lo_label.setText(f"{self._lo:g}")
        self.hi_label.setText(f"{self._hi:g}")
        self.value_label.setText(f"α = {self.alpha():.2f}")
