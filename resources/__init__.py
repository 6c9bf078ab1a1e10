"""The models the app ships (safetensors with a JSON manifest each), as package data.

``core.resources.RESOURCES`` is the one place that finds this folder, in a checkout and in
an installed wheel alike.
"""
