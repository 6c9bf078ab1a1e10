"""Sessions: what the user was exploring, saved as versioned JSON (.clipx), autosaved, restorable.

A session records the input (a procedural shape's record or a mesh file's path and up
axis), the edited sketch (PNG, base64), the mode, the prompts and attribute strengths,
alpha and the picked candidate. It never stores engine internals (codes, meshes): they
are recomputed from the input, so a session file stays small and survives engine updates.

Autosave writes ``autosave.clipx`` in the app's data folder every few seconds when
something changed, and at close. At launch the previous run's autosave is kept as
``last-session.clipx`` (:func:`keep_last_session`) before this run's first write, for
File ▸ Restore Last Session. A ``running`` marker beside it is created at start and removed at a
clean exit; finding it at start means the last run crashed, and the window offers to
restore the autosave.
"""

from __future__ import annotations

import base64
import json
import math
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from PySide6.QtCore import QObject, QStandardPaths, QTimer, Signal

from app.errors import UserError
from app.files import atomic_write_bytes
from core.errors import ClipXploreError
from core.explore.contract import MODES
from core.shapes.mesh import UP_AXES
from core.sketch.image_io import on_white

SESSION_FORMAT = "clipxplore-session"
SESSION_VERSION = 1
SESSION_SUFFIX = ".clipx"
AUTOSAVE_NAME = "autosave" + SESSION_SUFFIX
LAST_SESSION_NAME = "last-session" + SESSION_SUFFIX  # the previous run's autosave, kept at launch
RUNNING_MARKER = "running"
MAX_SESSION_BYTES = 32 * 1024 * 1024


class SessionError(UserError, ValueError):
    """A session file that cannot be read: not JSON, not a session, newer version, bad field."""


@dataclass
class SessionState:
    """Everything needed to bring an exploration back."""

    category: str
    source: dict[str, Any]  # {"kind": "shape", "shape": Shape.to_json()} | {"kind": "mesh", "path", "up"}
    mode: str = "attribute"
    attributes: dict[str, float] = field(default_factory=dict)  # ticked attribute -> strength
    text_target: str = ""
    text_source: str = ""
    alpha: float = 0.0
    picked_candidate: int | None = None
    n_candidates: int = 8
    sketch: np.ndarray | None = field(default=None, repr=False)  # edited sketch, (H, W) uint8

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data.pop("sketch")
        data["sketch_png"] = encode_png(self.sketch) if self.sketch is not None else None
        return {"format": SESSION_FORMAT, "version": SESSION_VERSION, **data}

    @staticmethod
    def from_json(data: Any, name: str = "the session") -> SessionState:
        if not isinstance(data, dict) or data.get("format") != SESSION_FORMAT:
            raise SessionError(f"{name} is not a CLIPXPlore session file")
        version = data.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or version < 1:
            raise SessionError(f"{name} has no valid version number; it may be damaged")
        if version > SESSION_VERSION:
            raise SessionError(f"{name} was saved by a newer CLIPXPlore (session version {version}); update the app to open it")
        try:
            png = data.get("sketch_png")
            if png is not None and not isinstance(png, str):
                raise SessionError(f"{name} has a damaged sketch image")
            sketch = decode_png(png, name) if png else None
            category = data["category"]
            if not isinstance(category, str):
                raise SessionError(f"{name} has a damaged category ({_short(category)})")
            source = data["source"]
            if not isinstance(source, dict) or source.get("kind") not in ("shape", "mesh"):
                raise SessionError(f"{name} does not say which shape was explored")
            if source["kind"] == "shape":
                _check_shape_record(source.get("shape"), category, name)
            else:
                mesh_path, up = source.get("path"), source.get("up", "y")
                if not isinstance(mesh_path, str) or not mesh_path.strip() or "\0" in mesh_path:
                    raise SessionError(f"{name} has no valid mesh file path")
                if up not in UP_AXES:
                    raise SessionError(f"{name} names an unknown up axis {_short(up)}")
            mode = data.get("mode", "attribute")
            if mode not in MODES:
                raise SessionError(f"{name} names an unknown mode {_short(mode)}")
            raw_attributes = data.get("attributes") or {}
            if not isinstance(raw_attributes, dict):
                raise SessionError(f"{name} has damaged attribute strengths")
            attributes = {str(k): _number(v, f"the strength of {str(k)[:40]!r}", name) for k, v in raw_attributes.items()}
            texts = {}
            for key in ("text_target", "text_source"):
                texts[key] = data.get(key, "")
                if not isinstance(texts[key], str):
                    raise SessionError(f"{name} has a damaged {key.replace('_', ' ')} (not text)")
                if len(texts[key]) > MAX_TEXT_CHARS:
                    raise SessionError(
                        f"{name} has a {len(texts[key]):,}-character {key.replace('_', ' ')}; "
                        f"the prompt fields hold at most {MAX_TEXT_CHARS:,}"
                    )
            n_candidates = _integer(data.get("n_candidates", 8), "the number of candidates", name, 1, MAX_CANDIDATES)
            picked = data.get("picked_candidate")
            return SessionState(
                category=category,
                source=dict(source),
                mode=mode,
                attributes=attributes,
                text_target=texts["text_target"],
                text_source=texts["text_source"],
                alpha=_number(data.get("alpha", 0.0), "α", name),
                picked_candidate=None
                if picked is None
                else _integer(picked, "the picked candidate", name, 0, MAX_CANDIDATES - 1),
                n_candidates=n_candidates,
                sketch=sketch,
            )
        except SessionError:
            raise
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            raise SessionError(f"{name} has a missing or bad field ({_short(exc)}); it may be damaged") from None


MAX_CANDIDATES = 64
MAX_TEXT_CHARS = 32767  # what the window's prompt fields (QLineEdit) hold
MAX_SKETCH_PX = 4096  # a sketch image's side; the canvas works at a few hundred pixels
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _short(value: Any, n: int = 60) -> str:
    text = repr(value) if not isinstance(value, BaseException) else str(value)
    return text if len(text) <= n else text[: n - 1] + "…"


def _number(value: Any, what: str, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SessionError(f"{name} has a damaged value for {what} ({_short(value)}); it may be damaged")
    try:
        x = float(value)
    except OverflowError:
        x = float("inf")
    if not math.isfinite(x):
        raise SessionError(f"{name} has a value for {what} that is not a finite number ({_short(value)})")
    return x


def _integer(value: Any, what: str, name: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise SessionError(f"{name} has a bad value for {what} ({_short(value)}; expected a whole number {lo}–{hi})")
    return int(value)


def _check_shape_record(record: Any, category: str, name: str) -> None:
    """A procedural shape's record must be what its seed rebuilds (its parameters follow from the seed)."""
    from core.errors import ClipXploreError
    from core.shapes import generate
    from core.shapes.world import Shape

    if not isinstance(record, dict):
        raise SessionError(f"{name} has a damaged shape record")
    try:
        shape = Shape.from_json(record)
        seed = record.get("seed")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise SessionError(f"{name} has a damaged shape record (seed {_short(seed)})")
        rebuilt = generate(shape.category, seed, dict(shape.attributes))
    except SessionError:
        raise
    except (ClipXploreError, KeyError, TypeError, ValueError, OverflowError) as exc:
        raise SessionError(f"{name} has a damaged shape record ({_short(exc)})") from None
    if shape.category != category:
        raise SessionError(f"{name} says it explores a {category} but holds a {_short(shape.category)} shape")
    if rebuilt.to_json() != record:  # exact: the saved record is Shape.to_json()
        raise SessionError(f"{name} has a shape record that its seed does not rebuild: it was changed or damaged")


def encode_png(image: np.ndarray) -> str:
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(image, dtype=np.uint8))
    if not ok:
        raise SessionError("the sketch could not be encoded as PNG")
    return base64.b64encode(buf.tobytes()).decode("ascii")


def decode_png(text: str, name: str = "the session") -> np.ndarray:
    try:
        raw = base64.b64decode(text, validate=True)
    except (ValueError, TypeError):
        raise SessionError(f"{name} has a damaged sketch image") from None
    # PNG only, and its size read from the header before anything is decoded (no image bombs)
    if raw[:8] != _PNG_SIGNATURE or len(raw) < 33 or raw[12:16] != b"IHDR":
        raise SessionError(f"{name} has a damaged sketch image (not a PNG)")
    width, height = int.from_bytes(raw[16:20], "big"), int.from_bytes(raw[20:24], "big")
    if not (0 < width <= MAX_SKETCH_PX and 0 < height <= MAX_SKETCH_PX):
        raise SessionError(f"{name} has a sketch image of {width}×{height} px; at most {MAX_SKETCH_PX} px a side is read")
    try:
        image = cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        image = on_white(image) if image is not None else None  # a transparent background is white paper
    except (cv2.error, ClipXploreError):
        image = None
    if image is None or image.ndim != 2 or image.dtype != np.uint8:
        raise SessionError(f"{name} has a damaged sketch image")
    return image


def save_session(path: str | os.PathLike, state: SessionState) -> Path:
    """Write ``state`` as a .clipx JSON file, atomically."""
    text = json.dumps(state.to_json(), indent=1, sort_keys=True)
    return atomic_write_bytes(path, text.encode("utf-8"))


def load_session(path: str | os.PathLike) -> SessionState:
    """Read a .clipx file; :class:`SessionError` in plain words for anything wrong with it."""
    path = Path(path)
    if not path.is_file():
        raise SessionError(f"session file not found: {path}")
    try:
        if path.stat().st_size > MAX_SESSION_BYTES:
            raise SessionError(f"{path.name} is too large to be a session file")
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise SessionError(f"{path.name} cannot be read ({exc.strerror or exc}); check the file and folder") from None
    except UnicodeDecodeError:
        raise SessionError(f"{path.name} is not a CLIPXPlore session file (it is not text)") from None
    try:
        data = json.loads(text)
    except (ValueError, RecursionError):  # JSONDecodeError, too many digits, nested too deep
        raise SessionError(f"{path.name} is not a CLIPXPlore session file (it is not JSON)") from None
    return SessionState.from_json(data, name=path.name)


def keep_last_session(data_dir: Path) -> Path | None:
    """Keep the previous run's autosave as ``last-session.clipx`` (before this run overwrites
    it); the kept file, or None when there was none. A damaged one is kept too: opening it
    says why it cannot be restored."""
    autosave = Path(data_dir) / AUTOSAVE_NAME
    kept = Path(data_dir) / LAST_SESSION_NAME
    try:
        data = autosave.read_bytes()
    except OSError:
        return kept if kept.is_file() else None
    atomic_write_bytes(kept, data)
    return kept


def default_data_dir() -> Path:
    """The per-user folder for autosaves (QStandardPaths.AppDataLocation)."""
    folder = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    return Path(folder or Path.home() / ".clipxplore")


class RunMarker:
    """A file that exists while the app runs; left behind, it means the last run crashed."""

    def __init__(self, data_dir: Path) -> None:
        self.path = Path(data_dir) / RUNNING_MARKER
        self.previous_run_crashed = False

    def mark_running(self) -> None:
        self.previous_run_crashed = self.path.exists()
        atomic_write_bytes(self.path, str(os.getpid()).encode("ascii"))

    def mark_clean_exit(self) -> None:
        self.path.unlink(missing_ok=True)


class Autosaver(QObject):
    """Every ``interval_ms``, asks for the current state and writes it when it changed.

    The snapshot is taken on the GUI thread (cheap); the write, with its fsync, runs on a
    small background thread so a slow disk never stalls the window.
    """

    saved = Signal(str)
    failed = Signal(object)  # the OSError, for the status bar

    def __init__(
        self,
        data_dir: Path,
        snapshot: Callable[[], SessionState | None],
        interval_ms: int,
        parent: QObject | None = None,
    ) -> None:
        super().__init__(parent)
        self.path = Path(data_dir) / AUTOSAVE_NAME
        self._snapshot = snapshot
        self._last_text: str | None = None
        self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="autosave")
        self.timer = QTimer(self)
        self.timer.setInterval(interval_ms)
        self.timer.timeout.connect(self.save_now)

    def start(self) -> None:
        self.timer.start()

    def stop(self) -> None:
        """Stop the timer and finish the write in progress."""
        self.timer.stop()
        self._writer.shutdown(wait=True)

    def save_now(self, wait: bool = False) -> bool:
        """Write the autosave if the state changed since the last write; True if one was started.

        ``wait=True`` returns only once the file is on disk (shutdown, tests).
        """
        state = self._snapshot()
        if state is None:
            return False
        text = json.dumps(state.to_json(), indent=1, sort_keys=True)
        if text == self._last_text:
            return False
        self._last_text = text
        try:
            future = self._writer.submit(self._write, text)
        except RuntimeError:  # stopped
            return False
        if wait:
            future.result()
        return True

    def _write(self, text: str) -> None:  # background thread
        try:
            atomic_write_bytes(self.path, text.encode("utf-8"))
        except OSError as exc:
            self._last_text = None  # try again next time
            self.failed.emit(exc)
        else:
            self.saved.emit(str(self.path))

    def load(self) -> SessionState | None:
        """The autosaved state, or None when there is none."""
        return load_session(self.path) if self.path.is_file() else None
