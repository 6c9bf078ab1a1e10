"""The GUI test environment works: a real Qt widget and a pyvistaqt viewport under Xvfb."""

from __future__ import annotations

import os

import pytest


def test_a_qt_widget_shows_on_the_virtual_display(qtbot):
    from PySide6.QtWidgets import QLabel

    label = QLabel("CLIPXPlore")
    qtbot.addWidget(label)
    label.show()
    qtbot.waitExposed(label)
    assert label.isVisible()


@pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="the 3D viewport needs an X server (Xvfb)")
def test_a_pyvistaqt_viewport_renders_a_mesh(qtbot):
    import numpy as np
    import pyvista as pv
    from pyvistaqt import QtInteractor

    from core.shapes import generate, primitive_mesh

    plotter = QtInteractor(auto_update=False)
    try:
        qtbot.addWidget(plotter)
        plotter.show()
        qtbot.waitExposed(plotter)
        plotter.add_mesh(pv.wrap(primitive_mesh(generate("chair", 0))), color="tan")
        plotter.reset_camera()
        img = plotter.screenshot(return_img=True)
        assert img.shape[2] == 3
        # the chair is drawn: the picture is not one flat colour
        assert np.unique(img.reshape(-1, 3), axis=0).shape[0] > 10
    finally:
        plotter.close()
