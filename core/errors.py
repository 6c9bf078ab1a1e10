"""The project's own exception types: each says what was wrong and what to do; and the words for
the system's errors (a full disk, a permission, memory), shared by the command line and the app."""

import errno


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


MEMORY_HINT = (
    "ran out of memory: close other programs, raise the memory limit (ulimit -v; 2 GB is enough for every mode), "
    "or use a smaller mesh or fewer --candidates"
)


def raise_if_out_of_memory(exc: BaseException) -> None:
    """Raise ``MemoryError`` when ``exc`` (a RuntimeError of torch, say) only says that memory ran out,
    so that it is not reported as a damaged file."""
    if isinstance(exc, MemoryError) or is_out_of_memory(exc):
        raise MemoryError(str(exc)) from exc


def is_out_of_memory(exc: BaseException) -> bool:
    text = str(exc).lower()
    return any(k in text for k in ("cannot allocate memory", "can't allocate memory", "out of memory", "failed to map"))


def system_error_message(exc: OSError) -> str:
    """One line for an error of the system, naming the file and what to do."""
    where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
    code = exc.errno
    if code in (errno.ENOSPC, errno.EDQUOT):
        return f"the disk is full{where}: free some space or write to another disk (nothing was left half written)"
    if code in (errno.EACCES, errno.EPERM):
        return f"permission denied{where}: check the file's permissions or choose a folder you can write to"
    if code == errno.EROFS:
        return f"the disk is read-only{where}: choose a folder on a writable disk"
    if code == errno.ENOMEM:
        return MEMORY_HINT
    if code == errno.ENOENT:
        return f"no such file or folder{where}: check the path"
    if code in (errno.ENOTDIR, errno.EISDIR, errno.EEXIST):
        return f"a file stands where a folder is needed, or a folder where a file is{where}: check the path"
    if code == errno.ELOOP:
        return f"the path loops through symbolic links{where}: fix the link"
    return f"the system refused the operation: {exc.strerror or exc}{where}; check the disk and the path"
