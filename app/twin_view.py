"""Linked views' left half: the input in a renderer of its own, beside the result's.

Side by side, the input and the result are drawn in two halves of one render window, each by
its own renderer, with one camera (turning one turns both, as MeshLab's and Blender's linked
views do) and the same lights. The input's half is drawn again only when something it shows
has changed: a slider frame changes the result alone, and the input's half (its 20-40k faces)
keeps the pixels of the last render in VTK's render framebuffer, the same as drawing it again
(tested pixel for pixel), for about a third of a render's time in software GL. Renders that VTK
or Qt start themselves (orbiting, resizing, exposing) draw both halves.

Only the GUI thread calls this, with the viewport's plotter (pyvistaqt's QtInteractor).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class TwinView:
    """The input's renderer in linked views (made on first use) and what it last drew."""

    def __init__(self, background: tuple[int, int, int]) -> None:
        self.background = background
        self.renderer: Any = None
        self.drawn: tuple | None = None  # state() at the last render that drew this half

    def shown(self, window: Any) -> bool:
        """Whether ``window`` (the plotter's render window) is split in two halves now."""
        return self.renderer is not None and bool(window.HasRenderer(self.renderer))

    def _made(self, main: Any) -> Any:
        if self.renderer is None:
            from vtkmodules.vtkRenderingCore import vtkRenderer

            twin = vtkRenderer()
            twin.SetBackground(*(c / 255.0 for c in self.background))
            twin.SetActiveCamera(main.GetActiveCamera())  # one camera: the two views turn together
            lights = main.GetLights()
            lights.InitTraversal()
            for _ in range(lights.GetNumberOfItems()):
                twin.AddLight(lights.GetNextItem())
            self.renderer = twin
        return self.renderer

    def split(self, plotter: Any, actors: Sequence[Any], on: bool) -> None:
        """Move the input's ``actors`` into the left half's renderer (``on``) or back into the one scene."""
        window = plotter.ren_win
        if on == self.shown(window):
            return
        main = plotter.renderer
        if on:
            twin = self._made(main)
            window.AddRenderer(twin)
            twin.SetViewport(0.0, 0.0, 0.5, 1.0)
            main.SetViewport(0.5, 0.0, 1.0, 1.0)
            source, target = main, twin
        else:
            source, target = self.renderer, main
            window.RemoveRenderer(self.renderer)
            main.SetViewport(0.0, 0.0, 1.0, 1.0)
        for actor in actors:
            source.RemoveActor(actor)
            target.AddActor(actor)

    def draw(self, plotter: Any, shows: Sequence[Any]) -> None:
        """Render the window; the input's half only when ``shows`` (its data, actors, their
        properties and mappers) or its renderer, the camera or the window's size changed."""
        if not self.shown(plotter.ren_win):
            plotter.render()
            return
        key = self.state(plotter.ren_win, shows)
        if key != self.drawn:
            plotter.render()
            self.drawn = key
            return
        self.renderer.SetDraw(False)
        try:
            plotter.render()
        finally:
            self.renderer.SetDraw(True)

    def state(self, window: Any, shows: Sequence[Any]) -> tuple:
        """VTK's modification times of this half's renderer, the camera and ``shows``, and the window's size."""
        parts = [self.renderer, self.renderer.GetActiveCamera(), *shows]
        return (tuple(int(p.GetMTime()) for p in parts), tuple(window.GetSize()))
