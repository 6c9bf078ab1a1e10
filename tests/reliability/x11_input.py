"""Real input for a real app process: X11 windows found by process id, and mouse and keyboard
events sent through the XTEST extension (libXtst), as a user's would arrive.

Only ctypes over the system's libX11 and libXtst (scripts/setup.sh installs libxtst6); no
tool or Python package beyond the standard library. ``X11Input.available()`` says whether
both libraries and a display are there.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import time
from dataclasses import dataclass

_Window = ctypes.c_ulong
_Atom = ctypes.c_ulong
IS_VIEWABLE = 2
ANY_PROPERTY_TYPE = 0


class _XWindowAttributes(ctypes.Structure):
    _fields_ = [
        ("x", ctypes.c_int),
        ("y", ctypes.c_int),
        ("width", ctypes.c_int),
        ("height", ctypes.c_int),
        ("border_width", ctypes.c_int),
        ("depth", ctypes.c_int),
        ("visual", ctypes.c_void_p),
        ("root", _Window),
        ("class_", ctypes.c_int),
        ("bit_gravity", ctypes.c_int),
        ("win_gravity", ctypes.c_int),
        ("backing_store", ctypes.c_int),
        ("backing_planes", ctypes.c_ulong),
        ("backing_pixel", ctypes.c_ulong),
        ("save_under", ctypes.c_int),
        ("colormap", ctypes.c_ulong),
        ("map_installed", ctypes.c_int),
        ("map_state", ctypes.c_int),
        ("all_event_masks", ctypes.c_long),
        ("your_event_mask", ctypes.c_long),
        ("do_not_propagate_mask", ctypes.c_long),
        ("override_redirect", ctypes.c_int),
        ("screen", ctypes.c_void_p),
    ]


def _load(name: str, fallback: str):
    path = ctypes.util.find_library(name) or fallback
    try:
        return ctypes.CDLL(path)
    except OSError:
        return None


@dataclass(frozen=True)
class XWindow:
    wid: int
    name: str
    pid: int | None
    x: int  # absolute, top-left of the client area
    y: int
    width: int
    height: int


class X11Input:
    """A connection to ``$DISPLAY`` for finding windows and sending XTEST input."""

    def __init__(self, display: str | None = None) -> None:
        self.x11 = _load("X11", "libX11.so.6")
        self.xtst = _load("Xtst", "libXtst.so.6")
        if self.x11 is None or self.xtst is None:
            raise OSError("libX11 or libXtst is not installed")
        x = self.x11
        x.XOpenDisplay.restype = ctypes.c_void_p
        x.XOpenDisplay.argtypes = [ctypes.c_char_p]
        x.XDefaultRootWindow.restype = _Window
        x.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
        x.XQueryTree.argtypes = [
            ctypes.c_void_p,
            _Window,
            ctypes.POINTER(_Window),
            ctypes.POINTER(_Window),
            ctypes.POINTER(ctypes.POINTER(_Window)),
            ctypes.POINTER(ctypes.c_uint),
        ]
        x.XFetchName.argtypes = [ctypes.c_void_p, _Window, ctypes.POINTER(ctypes.c_char_p)]
        x.XFree.argtypes = [ctypes.c_void_p]
        x.XInternAtom.restype = _Atom
        x.XInternAtom.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
        x.XGetWindowProperty.argtypes = [
            ctypes.c_void_p,
            _Window,
            _Atom,
            ctypes.c_long,
            ctypes.c_long,
            ctypes.c_int,
            _Atom,
            ctypes.POINTER(_Atom),
            ctypes.POINTER(ctypes.c_int),
            ctypes.POINTER(ctypes.c_ulong),
            ctypes.POINTER(ctypes.c_ulong),
            ctypes.POINTER(ctypes.c_void_p),
        ]
        x.XGetWindowAttributes.argtypes = [ctypes.c_void_p, _Window, ctypes.POINTER(_XWindowAttributes)]
        x.XTranslateCoordinates.argtypes = [
            ctypes.c_void_p,
            _Window,
            _Window,
            ctypes.c_int,
            ctypes.c_int,
            ctypes.POINTER(ctypes.c_int),
            ctypes.POINTER(ctypes.c_int),
            ctypes.POINTER(_Window),
        ]
        x.XStringToKeysym.restype = ctypes.c_ulong
        x.XStringToKeysym.argtypes = [ctypes.c_char_p]
        x.XKeysymToKeycode.restype = ctypes.c_ubyte
        x.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
        x.XSync.argtypes = [ctypes.c_void_p, ctypes.c_int]
        x.XCloseDisplay.argtypes = [ctypes.c_void_p]
        t = self.xtst
        t.XTestFakeMotionEvent.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_ulong]
        t.XTestFakeButtonEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        t.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]
        name = (display or os.environ.get("DISPLAY", "")).encode()
        self.dpy = x.XOpenDisplay(name)
        if not self.dpy:
            raise OSError(f"cannot open the X display {name.decode()!r}")
        self.root = x.XDefaultRootWindow(self.dpy)
        self._pid_atom = x.XInternAtom(self.dpy, b"_NET_WM_PID", 0)

    @staticmethod
    def available() -> bool:
        if not os.environ.get("DISPLAY"):
            return False
        try:
            X11Input().close()
        except OSError:
            return False
        return True

    def close(self) -> None:
        if self.dpy:
            self.x11.XCloseDisplay(self.dpy)
            self.dpy = None

    # --- windows -------------------------------------------------------------------------

    def _children(self, wid: int) -> list[int]:
        root, parent = _Window(), _Window()
        children = ctypes.POINTER(_Window)()
        n = ctypes.c_uint()
        if not self.x11.XQueryTree(
            self.dpy, wid, ctypes.byref(root), ctypes.byref(parent), ctypes.byref(children), ctypes.byref(n)
        ):
            return []
        out = [children[i] for i in range(n.value)]
        if children:
            self.x11.XFree(children)
        return out

    def _name(self, wid: int) -> str:
        name = ctypes.c_char_p()
        if self.x11.XFetchName(self.dpy, wid, ctypes.byref(name)) and name.value is not None:
            text = name.value.decode("latin-1")
            self.x11.XFree(name)
            return text
        return ""

    def _pid(self, wid: int) -> int | None:
        actual_type, fmt = _Atom(), ctypes.c_int()
        n, after = ctypes.c_ulong(), ctypes.c_ulong()
        data = ctypes.c_void_p()
        ok = self.x11.XGetWindowProperty(
            self.dpy,
            wid,
            self._pid_atom,
            0,
            1,
            0,
            ANY_PROPERTY_TYPE,
            ctypes.byref(actual_type),
            ctypes.byref(fmt),
            ctypes.byref(n),
            ctypes.byref(after),
            ctypes.byref(data),
        )
        try:
            if ok != 0 or not data.value or n.value < 1:
                return None
            return int(ctypes.cast(data, ctypes.POINTER(ctypes.c_ulong))[0])  # format-32 data arrives as longs
        finally:
            if data.value:
                self.x11.XFree(data)

    def screen_size(self) -> tuple[int, int]:
        attrs = _XWindowAttributes()
        self.x11.XGetWindowAttributes(self.dpy, self.root, ctypes.byref(attrs))
        return attrs.width, attrs.height

    def windows(self, pid: int | None = None) -> list[XWindow]:
        """The viewable application windows (of process ``pid``): the root's children and,
        under a reparenting window manager, the client windows inside its frames."""
        out = []
        for top in self._children(self.root):
            for wid in [top, *self._children(top)]:
                attrs = _XWindowAttributes()
                if not self.x11.XGetWindowAttributes(self.dpy, wid, ctypes.byref(attrs)) or attrs.map_state != IS_VIEWABLE:
                    continue
                owner = self._pid(wid)
                if owner is None or (pid is not None and owner != pid):
                    continue
                ax, ay, child = ctypes.c_int(), ctypes.c_int(), _Window()
                self.x11.XTranslateCoordinates(
                    self.dpy, wid, self.root, 0, 0, ctypes.byref(ax), ctypes.byref(ay), ctypes.byref(child)
                )
                out.append(XWindow(int(wid), self._name(wid), owner, ax.value, ay.value, attrs.width, attrs.height))
                break
        return out

    def wait_window(self, pid: int, name: str, timeout_s: float, alive=lambda: True) -> XWindow:
        """The viewable top-level window of ``pid`` titled ``name``, once it is there."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and alive():
            for win in self.windows(pid):
                if win.name == name:
                    return win
            time.sleep(0.2)
        raise TimeoutError(f"no window {name!r} of process {pid} after {timeout_s:.0f} s")

    # --- input ---------------------------------------------------------------------------

    def _sync(self) -> None:
        self.x11.XSync(self.dpy, 0)

    def move(self, x: int, y: int) -> None:
        self.xtst.XTestFakeMotionEvent(self.dpy, -1, int(x), int(y), 0)
        self._sync()

    def button(self, pressed: bool, button: int = 1) -> None:
        self.xtst.XTestFakeButtonEvent(self.dpy, button, int(pressed), 0)
        self._sync()

    def click(self, x: int, y: int, button: int = 1, pause_s: float = 0.05) -> None:
        self.move(x, y)
        time.sleep(pause_s)
        self.button(True, button)
        time.sleep(pause_s)
        self.button(False, button)
        time.sleep(pause_s)

    def drag(self, points: list[tuple[int, int]], button: int = 1, pause_s: float = 0.03) -> None:
        self.move(*points[0])
        time.sleep(pause_s)
        self.button(True, button)
        for p in points[1:]:
            time.sleep(pause_s)
            self.move(*p)
        time.sleep(pause_s)
        self.button(False, button)
        time.sleep(pause_s)

    def key(self, *names: str, pause_s: float = 0.05) -> None:
        """Press the keys named (X keysym names, e.g. ``"Control_L", "q"``) together, then release them."""
        codes = []
        for n in names:
            code = self.x11.XKeysymToKeycode(self.dpy, self.x11.XStringToKeysym(n.encode()))
            if not code:
                raise ValueError(f"no key for keysym {n!r}")
            codes.append(code)
        for c in codes:
            self.xtst.XTestFakeKeyEvent(self.dpy, c, 1, 0)
            self._sync()
            time.sleep(pause_s)
        for c in reversed(codes):
            self.xtst.XTestFakeKeyEvent(self.dpy, c, 0, 0)
            self._sync()
            time.sleep(pause_s)
