"""An X display for Drake's GL render engine (``sensor.renderer: gl``).

RenderEngineGl opens its OpenGL context through GLX, so it needs an X
server even off screen (Drake issue #21050). Where ``DISPLAY`` names one,
it is used. Otherwise the process starts its own virtual one, Xvfb, once, on
first use (Xvfb picks a free display number and writes it to a pipe,
``-displayfd``); a process started by one that made a display (a campaign's
worker) makes its own, so no worker renders through another's server or
outlives it. The server runs in a session (and so a process group) of its
own: a signal sent to the terminal's group (Ctrl-C), which a campaign's
driver handles for its workers, does not reach it.

The server must outlive every engine drawing through it: a server stopped
while an engine still holds its context ends the process with Xlib's "XIO:
fatal IO error" and exit status 1, and engines live as long as the Diagrams
that own them, to the very end of the interpreter. So the server is not
stopped at exit but just after it: a small watcher process holds the read
end of a pipe whose write end only this process (and what it forks) holds,
and stops the server when that pipe closes, however the process ended
(normal exit, an exception, ``kill -9``).

One process may render with both engines (the tests, the benchmarks that
compare them): VTK renders through EGL and leaves its context current in
the thread, and libglvnd then refuses GLX's MakeCurrent in that thread
(``X Error ... BadAccess ... X_GLXMakeCurrent``, which ends the process).
:func:`release_egl_context` lets go of it before each GL engine is made and
before each GL render; VTK makes its own current again when it next
renders.
"""

from __future__ import annotations

import ctypes
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time

from activeeye_drake.scenario import ScenarioError

# The pid of the process whose virtual display ``DISPLAY`` names, where it
# is one of ours (a child that inherits it makes its own).
OWNER_VARIABLE = "ACTIVEEYE_VIRTUAL_DISPLAY_PID"
# Xvfb's screen: GL renders into its own framebuffers, never to the screen.
SCREEN_SIZE = (64, 64)
# How long Xvfb may take to say which display it serves, s.
XVFB_START_TIMEOUT_S = 20.0

_WATCHER = """
import os, signal, sys
sys.stdin.buffer.read()
try:
    os.kill(int(sys.argv[1]), signal.SIGTERM)
except ProcessLookupError:
    pass
"""

# This process's own virtual display (the Xvfb process), and the pid that
# started it (a forked child holds its parent's objects and must not use them).
_display = None
_display_owner = None
_watcher = None
_egl = None


def gl_display_problem() -> str | None:
    """Why the GL engine could not get a display here (None if it can)."""
    if _own_display() is not None or _usable_display_variable():
        return None
    if shutil.which("Xvfb") is None:
        return ("sensor.renderer: gl needs an X display: DISPLAY is not set and Xvfb is not "
                "installed (Debian: apt-get install xvfb), or use sensor.renderer: vtk")
    return None


def ensure_gl_display() -> str:
    """An X display the GL engine can use (its name): ``DISPLAY`` where it
    is set by the user, else this process's own virtual display, started now
    if it is not yet. Raises ScenarioError (one line) where none can be."""
    global _display, _display_owner, _watcher
    if _own_display() is not None or _usable_display_variable():
        return os.environ["DISPLAY"]
    problem = gl_display_problem()
    if problem is not None:
        raise ScenarioError(problem)
    display, number = start_xvfb()
    # The pipe's write end is a bare descriptor, closed by the kernel when
    # this process ends and never by Python's shutdown (which destroys
    # objects, a Popen's pipe among them, while engines still live).
    read_end, write_end = os.pipe()
    subprocess.Popen([sys.executable, "-c", _WATCHER, str(display.pid)], stdin=read_end,
                     start_new_session=True)
    os.close(read_end)
    _watcher = write_end
    os.environ["DISPLAY"] = f":{number}"
    os.environ[OWNER_VARIABLE] = str(os.getpid())
    _display, _display_owner = display, os.getpid()
    return os.environ["DISPLAY"]


def start_xvfb() -> tuple[subprocess.Popen, int]:
    """A new Xvfb server, in a session of its own, and the display number it
    serves. Raises ScenarioError (one line, with Xvfb's last words) where it
    does not start in XVFB_START_TIMEOUT_S."""
    width, height = SCREEN_SIZE
    read_end, write_end = os.pipe()
    log = tempfile.TemporaryFile()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write_end), "-screen", "0", f"{width}x{height}x24",
         "-nolisten", "tcp", "-br"],
        pass_fds=[write_end], stdin=subprocess.DEVNULL, stdout=log, stderr=log,
        start_new_session=True)
    os.close(write_end)
    text = b""
    try:
        deadline = time.monotonic() + XVFB_START_TIMEOUT_S
        while not text.endswith(b"\n"):
            wait_s = deadline - time.monotonic()
            if wait_s <= 0 or not select.select([read_end], [], [], wait_s)[0]:
                break
            chunk = os.read(read_end, 64)
            if not chunk:               # Xvfb exited
                break
            text += chunk
    finally:
        os.close(read_end)
    if not text.strip().isdigit():
        server.kill()
        server.wait()
        log.seek(0)
        said = [line for line in log.read().decode(errors="replace").splitlines()
                if line.strip()]
        raise ScenarioError("sensor.renderer: gl: Xvfb did not start a display"
                            + (f" ({said[-1].strip()})" if said else ""))
    log.close()
    return server, int(text)


def virtual_display_pid() -> int | None:
    """The pid of this process's own Xvfb (None while it has none)."""
    display = _own_display()
    return None if display is None else display.pid


def _own_display():
    return _display if _display_owner == os.getpid() else None


def _usable_display_variable() -> bool:
    """Whether ``DISPLAY`` is set and not a parent's virtual display."""
    if not os.environ.get("DISPLAY"):
        return False
    owner = os.environ.get(OWNER_VARIABLE)
    return owner is None or owner == str(os.getpid())


def release_egl_context() -> None:
    """Makes no EGL context current in this thread (where one is: VTK's),
    so that the GL engine's GLX context can be."""
    global _egl
    if _egl is None:
        try:
            _egl = ctypes.CDLL("libEGL.so.1")
        except OSError:
            _egl = False
        else:
            _egl.eglGetCurrentDisplay.restype = ctypes.c_void_p
            _egl.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
    if _egl:
        display = _egl.eglGetCurrentDisplay()
        if display:
            _egl.eglMakeCurrent(display, None, None, None)
