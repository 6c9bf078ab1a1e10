"""The mode panel: how the user says where to go — attributes, a sentence, or the sketch.

Each tab turns its inputs into a :class:`core.explore.contract.DirectionSpec`; the window asks the
engine for the direction. Attributes compose: every ticked attribute adds its direction
times its strength.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QAbstractScrollArea,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QFrame,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPushButton,
    QScrollArea,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from core.explore.contract import MODES, DirectionSpec, Mode, check_mode

MODE_TITLES = {"attribute": "Attributes", "text": "Text", "sketch": "Sketch"}
HELP_COLOUR = (96, 96, 104)
ALPHA_HELP = "Then drag α under the 3D view to go further or less far, or press Show candidates to see several steps at once."


def _help(text: str) -> QLabel:
    """A short, wrapped explanation in a muted colour."""
    label = QLabel(text)
    label.setWordWrap(True)
    label.setObjectName("help")
    label.setStyleSheet(f"color: rgb{HELP_COLOUR};")
    return label


@dataclass(frozen=True)
class ModeConfig:
    strength_range: tuple[float, float] = (-2.0, 2.0)
    strength_step: float = 0.1
    default_strength: float = 1.0
    default_auto_candidates: int = 16
    max_attribute_rows_px: int = 360


def words(attribute: str) -> str:
    """``tall_back`` -> ``tall back``."""
    return attribute.replace("_", " ")


def text_suggestions(category: str, attributes: tuple[str, ...], present: Mapping[str, bool]) -> list[str]:
    """Target sentences built from the attribute list: add what is missing, remove what is there."""
    out = []
    for a in attributes:
        out.append(f"a {category} {'without' if present.get(a) else 'with'} {words(a)}")
    return out


class _AttributeRow:
    def __init__(self, name: str, config: ModeConfig) -> None:
        self.name = name
        self.check = QCheckBox(words(name))
        self.check.setObjectName(f"attr-{name}")
        self.strength = QDoubleSpinBox()
        self.strength.setObjectName(f"strength-{name}")
        self.strength.setRange(*config.strength_range)
        self.strength.setSingleStep(config.strength_step)
        self.strength.setDecimals(2)
        self.strength.setValue(config.default_strength)
        self.strength.setToolTip("Strength: how much of this attribute's direction to add (negative removes it)")
        self.present = QLabel("")


class ModePanel(QWidget):
    """Tabs for the three modes.

    Signals
    -------
    modeChanged(str)
    attributesChanged(object)      dict of ticked attribute -> strength
    textRequested(str, str)        target, source
    sketchRequested()              "Use my sketch"
    autoAlphaRequested()           "Auto α"
    liveToggled(bool)              "Live" (re-run on every pause in drawing)
    """

    modeChanged = Signal(str)
    attributesChanged = Signal(object)
    textRequested = Signal(str, str)
    sketchRequested = Signal()
    autoAlphaRequested = Signal()
    liveToggled = Signal(bool)

    def __init__(self, config: ModeConfig | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.config = config or ModeConfig()
        self._rows: dict[str, _AttributeRow] = {}
        self._category = ""
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        self.tabs = QTabWidget()
        self.tabs.setObjectName("modeTabs")
        layout.addWidget(self.tabs)
        self.tabs.addTab(self._build_attribute_tab(), MODE_TITLES["attribute"])
        self.tabs.addTab(self._build_text_tab(), MODE_TITLES["text"])
        self.tabs.addTab(self._build_sketch_tab(), MODE_TITLES["sketch"])
        self.tabs.currentChanged.connect(lambda i: self.modeChanged.emit(MODES[i]))

    # --- building ------------------------------------------------------------------------

    def _build_attribute_tab(self) -> QWidget:
        page = QWidget()
        outer = QVBoxLayout(page)
        outer.addWidget(_help("Tick the parts to add. A negative strength removes a part; ticks add up."))
        self._attr_host = QWidget()
        self._attr_grid = QGridLayout(self._attr_host)
        self._attr_grid.setColumnStretch(0, 1)
        self._attr_grid.setContentsMargins(2, 2, 2, 2)
        scroll = self._attr_scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setFrameShape(QFrame.Shape.NoFrame)
        scroll.setSizeAdjustPolicy(QAbstractScrollArea.SizeAdjustPolicy.AdjustToContents)
        scroll.setWidget(self._attr_host)
        outer.addWidget(scroll)
        self.clear_attributes_button = QPushButton("Untick all")
        self.clear_attributes_button.clicked.connect(self.clear_attributes)
        outer.addWidget(self.clear_attributes_button)
        outer.addWidget(_help(ALPHA_HELP))
        outer.addStretch(1)
        return page

    def _build_text_tab(self) -> QWidget:
        page = QWidget()
        form = QFormLayout(page)
        self.source_edit = QLineEdit()
        self.source_edit.setObjectName("textSource")
        self.source_edit.setToolTip(
            "What the shape is now (T). A plain “a chair” works best: every part named here is pushed away too"
        )
        self.target_edit = QLineEdit()
        self.target_edit.setObjectName("textTarget")
        self.target_edit.setPlaceholderText("e.g. a chair with armrests")
        self.target_edit.setToolTip("What you want (T'); press Enter to explore")
        self.target_edit.returnPressed.connect(self._request_text)
        self.suggestions = QComboBox()
        self.suggestions.setObjectName("textSuggestions")
        self.suggestions.activated.connect(self._suggestion_picked)
        self.text_button = QPushButton("Explore")
        self.text_button.setObjectName("textExplore")
        self.text_button.clicked.connect(self._request_text)
        form.addRow(
            _help(
                "Say what the shape should become. “From” starts as the plain name of the category: every part named there "
                "is pushed away too, so name a part in it only to take that part off (“a chair with armrests” → “a chair”)."
            )
        )
        self.description_label = _help("")
        self.description_label.setObjectName("textDescription")
        form.addRow("From", self.source_edit)
        form.addRow(self.description_label)
        form.addRow("Make it", self.target_edit)
        form.addRow("Suggestions", self.suggestions)
        form.addRow(self.text_button)
        form.addRow(_help(ALPHA_HELP))
        return page

    def _build_sketch_tab(self) -> QWidget:
        page = QWidget()
        layout = QVBoxLayout(page)
        layout.addWidget(
            _help(
                "Edit the sketch on the left: draw what you want added, erase (right button) what should go. "
                "The shape changes where your drawing does. Then use it, or let Auto α pick the step along the way."
            )
        )
        row = QHBoxLayout()
        self.sketch_button = QPushButton("Use my sketch")
        self.sketch_button.setObjectName("sketchExplore")
        self.sketch_button.clicked.connect(self.sketchRequested)
        self.auto_button = QPushButton("Auto α")
        self.auto_button.setObjectName("autoAlpha")
        self.auto_button.setToolTip("Pick the candidate whose sketch is closest to your edit")
        self.auto_button.clicked.connect(self.autoAlphaRequested)
        row.addWidget(self.sketch_button)
        row.addWidget(self.auto_button)
        layout.addLayout(row)
        self.live_box = QCheckBox("Live: update while I draw")
        self.live_box.setObjectName("liveSketch")
        self.live_box.setChecked(True)
        self.live_box.toggled.connect(self.liveToggled)
        layout.addWidget(self.live_box)
        layout.addWidget(_help("“Original” (O) above the sketch lays the rendered sketch under your edit, in blue."))
        layout.addStretch(1)
        return page

    # --- attributes ----------------------------------------------------------------------

    def set_attributes(self, category: str, attributes: tuple[str, ...], present: Mapping[str, bool]) -> None:
        """Rebuild the attribute rows for a new input (unticked), and the text suggestions."""
        self._category = category
        for row in self._rows.values():
            for w in (row.check, row.strength, row.present):
                self._attr_grid.removeWidget(w)
                w.deleteLater()
        self._rows = {}
        for i, name in enumerate(attributes):
            row = _AttributeRow(name, self.config)
            row.present.setText("has it" if present.get(name) else "")
            row.present.setEnabled(False)
            row.check.toggled.connect(self._attributes_edited)
            row.strength.valueChanged.connect(lambda _v, r=row: self._strength_edited(r))
            self._attr_grid.addWidget(row.check, i, 0)
            self._attr_grid.addWidget(row.present, i, 1)
            self._attr_grid.addWidget(row.strength, i, 2)
            self._rows[name] = row
        for r in range(self._attr_grid.rowCount()):
            self._attr_grid.setRowStretch(r, 0)
        self._attr_grid.setRowStretch(len(self._rows), 1)  # rows packed at the top
        # as tall as the rows (up to a limit, then it scrolls), so the hints sit under them
        # (from the rows' own size hints: the new rows are not shown yet, so the grid's hint leaves them out)
        if self._rows:
            row = next(iter(self._rows.values()))
            row_px = max(row.check.sizeHint().height(), row.strength.sizeHint().height()) + self._attr_grid.spacing()
            margins = self._attr_grid.contentsMargins()
            rows_px = len(self._rows) * row_px + margins.top() + margins.bottom()
            self._attr_scroll.setMinimumHeight(min(rows_px, self.config.max_attribute_rows_px))
        self.suggestions.clear()
        self.suggestions.addItem("— pick one —", None)
        for s in text_suggestions(category, tuple(attributes), present):
            self.suggestions.addItem(s, s)

    def attribute_names(self) -> tuple[str, ...]:
        return tuple(self._rows)

    def checkbox(self, attribute: str) -> QCheckBox:
        return self._rows[attribute].check

    def strength_box(self, attribute: str) -> QDoubleSpinBox:
        return self._rows[attribute].strength

    def weights(self) -> dict[str, float]:
        """The ticked attributes with their strengths."""
        return {n: float(r.strength.value()) for n, r in self._rows.items() if r.check.isChecked()}

    def set_weights(self, weights: Mapping[str, float], notify: bool = False) -> None:
        for name, row in self._rows.items():
            for w in (row.check, row.strength):
                w.blockSignals(True)
            row.check.setChecked(name in weights)
            if name in weights:
                row.strength.setValue(float(weights[name]))
            for w in (row.check, row.strength):
                w.blockSignals(False)
        if notify:
            self._attributes_edited()

    def clear_attributes(self) -> None:
        self.set_weights({}, notify=True)

    def _attributes_edited(self) -> None:
        self.attributesChanged.emit(self.weights())

    def _strength_edited(self, row: _AttributeRow) -> None:
        if row.check.isChecked():  # an unticked row's strength asks for nothing
            self._attributes_edited()

    # --- text ----------------------------------------------------------------------------

    def set_description(self, source: str, description: str) -> None:
        """The text source T (the category's neutral phrase) and what the app reads the shape as."""
        self.source_edit.setText(source)
        self.source_edit.setCursorPosition(0)
        self.description_label.setText(f"The app reads this shape as: {description}" if description else "")

    def text_pair(self) -> tuple[str, str]:
        return self.target_edit.text().strip(), self.source_edit.text().strip()

    def set_text(self, target: str, source: str) -> None:
        self.target_edit.setText(target)
        self.source_edit.setText(source)
        self.source_edit.setCursorPosition(0)

    def _suggestion_picked(self, index: int) -> None:
        text = self.suggestions.itemData(index)
        if text:
            self.target_edit.setText(str(text))
            self._request_text()

    def _request_text(self) -> None:
        target, source = self.text_pair()
        self.textRequested.emit(target, source)

    # --- mode ----------------------------------------------------------------------------

    def mode(self) -> Mode:
        return MODES[self.tabs.currentIndex()]

    def set_mode(self, mode: str, notify: bool = False) -> None:
        index = MODES.index(check_mode(mode))  # an unknown mode: ExploreError, a ValueError
        self.tabs.blockSignals(not notify)
        try:
            self.tabs.setCurrentIndex(index)
        finally:
            self.tabs.blockSignals(False)

    def live(self) -> bool:
        return self.live_box.isChecked()

    def spec(self, sketch: np.ndarray | None = None) -> DirectionSpec | None:
        """The current tab's request, or None when it asks for nothing yet."""
        mode = self.mode()
        if mode == "attribute":
            weights = self.weights()
            return DirectionSpec("attribute", weights=weights) if weights else None
        if mode == "text":
            target, source = self.text_pair()
            return DirectionSpec("text", target=target, source=source) if target else None
        return DirectionSpec("sketch", sketch=sketch) if sketch is not None else None
