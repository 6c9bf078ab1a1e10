"""The project's own exception types: each says what was wrong and what to do."""


class ClipXploreError(Exception):
    """Base class of every error the engine reports to a user."""


class ShapeError(ClipXploreError, ValueError):
    """A shape request the world cannot satisfy (unknown category or attribute, bad params)."""


class MeshLoadError(ClipXploreError, ValueError):
    """A mesh file that cannot be loaded: missing, unknown format, empty, broken or too big."""


class DatasetError(ClipXploreError, ValueError):
    """A dataset request that cannot be met (too few shapes for the attribute balance...)."""


class VLError(ClipXploreError, ValueError):
    """A vision-language request that cannot be met (bad sketch or text, missing weights)."""


class ExploreError(ClipXploreError, ValueError):
    """An exploration request that cannot be met (unknown attribute, empty edit, zero direction...)."""


class ExploreCancelled(ExploreError):
    """The user cancelled a running start (co-optimization)."""
