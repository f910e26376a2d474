"""Real drag and drop (XDND) onto the real window, under a virtual display.

Each test starts its own Xvfb on a free display (``-displayfd``) and runs
this file as a script in a fresh process (pyglet picks X11 or headless once
per process; the other tests import it headless).  The script opens the real
window (``game.app.window.start``) on a small model and is also the drag
source, through a second X connection (python-xlib, requirements-test.txt):
it sends XdndEnter / XdndPosition / XdndDrop and answers the selection
request with the file's URI.  pyglet's loop is pumped one step at a time
(``platform_event_loop.step`` with a bounded wait on the X connection, then
``window.draw``), with a fake clock of 1/60 s a frame; the script prints
what it saw as one JSON line.

pyglet 2.1.19's XdndEnter handler raises TypeError for a source offering
three or fewer types (the types in the message itself): that drop must open
the file like one with a type list.
"""
import concurrent.futures
import json
import os
import subprocess
import sys
import urllib.parse

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODELS = os.path.join(ROOT, "assets", "models")
START = os.path.join(MODELS, "01_01.bvh")
DROPPED = os.path.join(MODELS, "Boxing_Toes.bvh")
DROPPED_TOO = os.path.join(MODELS, "animation_with_skeleton.fbx")
CLOSING = "driver: closing the window"
STEPS = 600            # pump steps at most per exchange (each waits <= 0.05 s for X)
LOAD_SECONDS = 100     # a load's time at most (they take a second or two)
HANG_SECONDS = 240     # the driver dumps its threads' stacks and exits after this long


# --- the tests (pytest side) ------------------------------------------------------------

@pytest.fixture
def display():
    """A fresh Xvfb on a free display number; yields ":N"."""
    read, write = os.pipe()
    try:
        server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "800x600x24",
                                   "-nolisten", "tcp"], pass_fds=(write,),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except FileNotFoundError:
        pytest.fail("Xvfb is missing: install the Debian package xvfb (scripts/setup.sh --test does)")
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()        # written once the server accepts clients
    try:
        assert number, "Xvfb did not start"
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(timeout=30)


def drive(display, tmp_path, *args):
    """Run this file's driver on ``display``: (its JSON report, its stderr)."""
    env = dict(os.environ, DISPLAY=display, PYTHONPATH=ROOT, VIEWER_LOG_DIR=str(tmp_path / "log"))
    env.pop("WAYLAND_DISPLAY", None)
    result = subprocess.run([sys.executable, os.path.abspath(__file__), *args], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=HANG_SECONDS + 60)
    assert result.returncode == 0, result.stderr[-6000:]
    return json.loads(result.stdout.strip().splitlines()[-1]), result.stderr


def test_drops_open_the_file_and_name_it_in_the_title(display, tmp_path):
    """Text dropped (no file: refused), then a file from a source offering
    three types (the pyglet 2.1.19 crash), then one with a type list: each
    file opens, the title names it, nothing failed."""
    report, stderr = drive(display, tmp_path, "drops", START, DROPPED, DROPPED_TOO)
    assert report["start"]["title"].endswith(f" - {START}")
    assert report["refused"] == dict(accepted=0, finished=0, path=START, loading=False, status="")
    few, many = report["drops"]
    assert few["accepted"] and few["path"] == DROPPED and few["title"].endswith(f" - {DROPPED}")
    assert many["accepted"] and many["path"] == DROPPED_TOO
    assert many["title"].endswith(f" - {DROPPED_TOO}") and many["wm_name"] == many["title"]
    for drop in (few, many):
        assert drop["status"] == "" and drop["later_seconds"] > drop["seconds"]   # still playing
    assert not (tmp_path / "log" / "viewer.log").exists()      # no callback failed
    assert "error" not in stderr and report["exit"] == 0


def test_a_bad_file_reaches_stderr_while_the_window_is_open(display, tmp_path):
    bad = tmp_path / "take 2.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    report, stderr = drive(display, tmp_path, "bad", str(bad))
    lines = stderr.splitlines()
    errors = [k for k, line in enumerate(lines) if line.startswith(f"main.py: error: {bad}: ")]
    assert len(errors) == 1 and errors[0] < lines.index(CLOSING)   # once, before the window closed
    assert report["status"] == f"error: {lines[errors[0]][len('main.py: error: '):]}"
    assert report["exit"] == 1


# --- the driver (this file run as a script, in the window's process) --------------------

class FakeClock:
    """Seconds advancing 1/60 per reading (one reading a frame)."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        self.now += 1.0 / 60.0
        return self.now


class DragSource:
    """An XDND source on its own X connection, dragging onto ``target`` (an X window id)."""

    def __init__(self, target: int):
        from Xlib import X
        from Xlib import display as xdisplay
        self.x = xdisplay.Display()
        self.root = self.x.screen().root
        self.target = self.x.create_resource_object("window", target)
        self.window = self.root.create_window(0, 0, 1, 1, 0, X.CopyFromParent)
        self.status = None          # l[1] of the last XdndStatus (bit 0: the drop is accepted)
        self.finished = None        # l[1] of the last XdndFinished sent to us (1: accepted)
        self.uri = b""

    def atom(self, name: str) -> int:
        return self.x.intern_atom(name)

    def send(self, name: str, data: list) -> None:
        """A 32-bit ClientMessage ``name`` to the target; synced: the server has queued it."""
        from Xlib.protocol import event
        message = event.ClientMessage(window=self.target, client_type=self.atom(name),
                                      data=(32, (data + [0] * 5)[:5]))
        self.target.send_event(message, event_mask=0, propagate=False)
        self.x.sync()

    def enter(self, types: list[str]) -> None:
        """XdndEnter (version 5): up to three types in the message, more through XdndTypeList."""
        from Xlib import Xatom
        atoms = [self.atom(name) for name in types]
        flags = 5 << 24
        if len(atoms) > 3:
            self.window.change_property(self.atom("XdndTypeList"), Xatom.ATOM, 32, atoms)
            flags |= 1
        self.send("XdndEnter", [self.window.id, flags] + (atoms if len(atoms) <= 3 else atoms[:3]))

    def position(self) -> None:
        from Xlib import X
        at = self.root.translate_coords(self.target, 100, 100)      # (100, 100) in the window
        self.send("XdndPosition", [self.window.id, 0, (at.x << 16) | at.y, X.CurrentTime,
                                   self.atom("XdndActionCopy")])

    def drop(self, path: str) -> None:
        from Xlib import X
        self.uri = ("file://" + urllib.parse.quote(path) + "\r\n").encode()
        self.window.set_selection_owner(self.atom("XdndSelection"), X.CurrentTime)
        self.send("XdndDrop", [self.window.id, 0, X.CurrentTime])

    def serve(self) -> None:
        """Take the replies: XdndStatus; a SelectionRequest gets the file's URI."""
        from Xlib import X
        from Xlib.protocol import event
        while self.x.pending_events():
            ev = self.x.next_event()
            if ev.type == X.ClientMessage and ev.client_type == self.atom("XdndStatus"):
                self.status = ev.data[1][1]
            elif ev.type == X.ClientMessage and ev.client_type == self.atom("XdndFinished"):
                self.finished = ev.data[1][1]
            elif ev.type == X.SelectionRequest:
                ev.requestor.change_property(ev.property, ev.target, 8, self.uri)
                notify = event.SelectionNotify(time=ev.time, requestor=ev.requestor,
                                               selection=ev.selection, target=ev.target,
                                               property=ev.property)
                ev.requestor.send_event(notify, event_mask=0, propagate=False)
                self.x.flush()

    def title(self) -> tuple[str, str]:
        """The target's (_NET_WM_NAME, WM_NAME)."""
        net = self.target.get_full_property(self.atom("_NET_WM_NAME"), self.atom("UTF8_STRING"))
        return net.value.decode(), self.target.get_wm_name()


def pump(source, done) -> bool:
    """pyglet's loop one step at a time (waiting <= 0.05 s on X each) until ``done()``."""
    import pyglet
    for _ in range(STEPS):
        if done():
            return True
        pyglet.app.platform_event_loop.step(0.05)
        if source is not None:
            source.serve()
    return done()


def loaded(handlers) -> None:
    """Wait for the background load, then one frame installs it."""
    viewer = handlers.viewer
    if viewer._future is not None:
        done, _ = concurrent.futures.wait([viewer._future], timeout=LOAD_SECONDS)
        assert done, f"{viewer._loading_path} did not load within {LOAD_SECONDS} s"
    handlers.window.draw(1 / 60)


def frames(handlers, count: int) -> None:
    for _ in range(count):
        handlers.window.draw(1 / 60)


def _opened(handlers, source) -> dict:
    viewer = handlers.viewer
    seconds = viewer.playback().seconds
    frames(handlers, 5)
    title, wm_name = source.title()
    return dict(path=viewer.path, title=title, wm_name=wm_name, status=viewer.status,
                seconds=seconds, later_seconds=viewer.playback().seconds, accepted=source.status)


def open_viewer(path: str):
    """The real window on ``path``, set up as pyglet.app.run does, once loaded."""
    import pyglet

    from game.app import window as app
    handlers = app.start(path, clock=FakeClock())
    pyglet.window.Window._enable_event_queue = False     # events dispatched at once
    handlers.window.dispatch_pending_events()
    loaded(handlers)
    return handlers


def drops(start_model: str, *paths: str) -> dict:
    """Open ``start_model``, then drop each of ``paths``: the first from a
    source offering three types, the next ones with a type list."""
    from game.app import window as app
    handlers = open_viewer(start_model)
    source = DragSource(handlers.window._window)
    report = {"start": dict(title=source.title()[0], path=handlers.viewer.path), "drops": [],
              "refused": refused(handlers, source)}
    for k, path in enumerate(paths):
        viewer = handlers.viewer
        types = ["text/uri-list", "text/plain", "UTF8_STRING"]
        source.enter(types if k == 0 else types + ["TEXT", "STRING", "text/x-moz-url"])
        source.status = None
        source.position()
        assert pump(source, lambda: source.status is not None), "no XdndStatus"
        source.drop(path)
        assert pump(source, lambda: bool(viewer.input.dropped) or viewer._future is not None), "no drop"
        handlers.window.draw(1 / 60)                     # the frame that starts the load
        loaded(handlers)
        report["drops"].append(_opened(handlers, source))
    print(CLOSING, file=sys.stderr, flush=True)
    report["exit"] = app.finish(handlers)
    return report


def refused(handlers, source) -> dict:
    """Drag text (no file) onto the window and drop it: refused, nothing opened."""
    viewer = handlers.viewer
    source.enter(["text/plain", "UTF8_STRING"])
    source.position()
    assert pump(source, lambda: source.status is not None), "no XdndStatus"
    source.drop("/not/a/file")
    assert pump(source, lambda: source.finished is not None), "no XdndFinished"
    frames(handlers, 2)
    report = dict(accepted=source.status, finished=source.finished, path=viewer.path,
                  loading=viewer._future is not None, status=viewer.status)
    source.status = source.finished = None
    return report


def bad(path: str) -> dict:
    """Open the bad file ``path``: its error is shown (and on stderr) while the window is open."""
    from game.app import window as app
    handlers = open_viewer(path)
    frames(handlers, 3)
    status = handlers.viewer.status
    print(CLOSING, file=sys.stderr, flush=True)
    return dict(status=status, exit=app.finish(handlers))


if __name__ == "__main__":
    import faulthandler
    faulthandler.dump_traceback_later(HANG_SECONDS, exit=True)       # a hang shows where
    mode, *arguments = sys.argv[1:]
    print(json.dumps({"drops": drops, "bad": bad}[mode](*arguments)), flush=True)
