"""What the app remembers between runs (QSettings): last category, folders, window layout, VL
backend, and the up axis chosen for each mesh file."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from PySide6.QtCore import QByteArray, QSettings

ORGANIZATION = "CLIPXPlore"
APPLICATION = "CLIPXPlore"
DEFAULT_CATEGORY = "chair"
DEFAULT_VL_BACKEND = "embedded"  # or "openai-clip:PATH" (a local CLIP ViT-B/32 folder)
RECENT_SESSIONS = 8  # how many File ▸ Recent sessions lists
DEFAULT_UP_AXIS = "auto"  # guess it (core.shapes.mesh.guess_up_axis)


def valid_vl_backend(spec: str) -> bool:
    """``embedded`` or ``openai-clip:PATH`` with a non-empty path."""
    spec = spec.strip()
    return spec == "embedded" or (spec.startswith("openai-clip:") and len(spec) > len("openai-clip:"))


class AppSettings:
    """Typed access to a ``QSettings`` store (the user's, or a file one passed in by tests)."""

    def __init__(self, store: QSettings | None = None) -> None:
        self.store = store if store is not None else QSettings(ORGANIZATION, APPLICATION)

    def _str(self, key: str, default: str) -> str:
        value = self.store.value(key, default)
        return str(value) if value is not None else default

    @property
    def last_category(self) -> str:
        return self._str("browser/category", DEFAULT_CATEGORY)

    @last_category.setter
    def last_category(self, value: str) -> None:
        self.store.setValue("browser/category", value)

    def up_axis_for(self, path: str | os.PathLike) -> str | None:
        """The up axis the user chose for this mesh file, if they chose one (else it is guessed)."""
        value = self.store.value(_file_key("up_axes", path))
        return str(value) if value is not None else None

    def set_up_axis_for(self, path: str | os.PathLike, axis: str) -> None:
        """Remember ``axis`` for this file only ("auto" forgets the choice)."""
        key = _file_key("up_axes", path)
        if axis == DEFAULT_UP_AXIS:
            self.store.remove(key)
        else:
            self.store.setValue(key, axis)

    @property
    def vl_backend(self) -> str:
        spec = self._str("engine/vl_backend", DEFAULT_VL_BACKEND)
        return spec if valid_vl_backend(spec) else DEFAULT_VL_BACKEND

    @vl_backend.setter
    def vl_backend(self, value: str) -> None:
        if not valid_vl_backend(value):
            raise ValueError(f"the vision-language backend must be 'embedded' or 'openai-clip:PATH', got {value!r}")
        self.store.setValue("engine/vl_backend", value.strip())

    def recent_sessions(self) -> list[Path]:
        """Session files saved or opened lately, newest first, those still there."""
        try:
            paths = json.loads(self._str("sessions/recent", "[]"))
        except ValueError:
            return []
        return [Path(p) for p in paths if isinstance(p, str) and Path(p).is_file()][:RECENT_SESSIONS]

    def add_recent_session(self, path: str | os.PathLike) -> None:
        path = str(Path(path).resolve())
        kept = [str(p) for p in self.recent_sessions() if str(p) != path]
        self.store.setValue("sessions/recent", json.dumps([path, *kept][:RECENT_SESSIONS]))

    def folder(self, purpose: str) -> str:
        """Last folder used for ``purpose`` ("mesh", "export", "session"); home by default."""
        folder = self._str(f"folders/{purpose}", "")
        return folder if folder and Path(folder).is_dir() else str(Path.home())

    def set_folder(self, purpose: str, path: str | Path) -> None:
        path = Path(path)
        self.store.setValue(f"folders/{purpose}", str(path if path.is_dir() else path.parent))

    def window_geometry(self) -> QByteArray | None:
        value = self.store.value("window/geometry")
        return value if isinstance(value, QByteArray) and not value.isEmpty() else None

    def window_state(self) -> QByteArray | None:
        value = self.store.value("window/state")
        return value if isinstance(value, QByteArray) and not value.isEmpty() else None

    def save_window(self, geometry: QByteArray, state: QByteArray) -> None:
        self.store.setValue("window/geometry", geometry)
        self.store.setValue("window/state", state)

    def sync(self) -> None:
        self.store.sync()


def _file_key(group: str, path: str | os.PathLike) -> str:
    """A settings key per file (a digest of its absolute path: QSettings keys cannot hold every path)."""
    digest = hashlib.sha1(str(Path(path).resolve()).encode("utf-8")).hexdigest()[:16]
    return f"{group}/{digest}"
