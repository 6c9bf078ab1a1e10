"""CLIPXPlore engine: shape world, sketches, vision-language and shape spaces, exploration.

Nothing under ``core`` imports Qt or pyvista (``tests/test_layout.py`` enforces it), so every
feature of the app can be driven from a script or the ``clipxplore`` command line.
"""

__version__ = "0.1.0"
