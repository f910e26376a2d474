"""Errors of the application: each of its own kind, raised as built (never
rebuilt from its text), one line for the user; constants written once; in
the window: errors on stderr at once, shown until dismissed or replaced,
wrapped to the window's width, internal ones logged with their traceback."""
import ast
import inspect
import os
import subprocess
import sys

import pytest

from game.core.errors import DisplayError, ModelError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_no_display_is_a_display_error(monkeypatch):
    from game.app import cli
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(DisplayError) as caught:
        cli._run_window(os.path.join(ROOT, "assets", "models", "01_01.bvh"), None)
    assert caught.value.subject == "window" and "DISPLAY is not set" in caught.value.problem


def test_a_screenshot_of_a_bad_file_raises_the_loaders_error_itself(tmp_path):
    """The file name has ": " in it: the error is not rebuilt from its text."""
    bad = tmp_path / "take: 2.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    from game.app import screenshot
    with pytest.raises(ModelError) as caught:
        screenshot.screenshot(str(bad), str(tmp_path / "out.png"), 0.0, (64, 48))
    assert caught.value.source == str(bad)
    assert not caught.value.problem.startswith("2.bvh")
    assert not (tmp_path / "out.png").exists()


def test_an_unwritable_screenshot_is_an_output_error(tmp_path):
    out = tmp_path / "missing-folder" / "shot.png"
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"),
                             os.path.join(ROOT, "assets", "models", "01_01.bvh"),
                             "--screenshot", str(out), "--size", "64x48"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    assert result.stderr.startswith(f"main.py: error: {out}: cannot write the screenshot")
    assert len(result.stderr.strip().splitlines()) == 1


def test_the_crossfade_default_is_written_once():
    from game.anim.crossfade import DEFAULT_SECONDS
    from game.app import cli, viewer
    parser = cli.build_parser()
    assert parser.get_default("crossfade") == DEFAULT_SECONDS
    assert inspect.signature(viewer.Viewer).parameters["crossfade"].default == DEFAULT_SECONDS
    assert inspect.signature(cli._run_window).parameters["crossfade"].default == DEFAULT_SECONDS
    # the window's run (importing it needs a display): its default is the same name
    tree = ast.parse(open(os.path.join(ROOT, "game", "app", "window.py")).read())
    run = next(node for node in tree.body if isinstance(node, ast.FunctionDef) and node.name == "run")
    defaults = dict(zip([a.arg for a in run.args.args][-len(run.args.defaults):], run.args.defaults))
    assert isinstance(defaults["crossfade"], ast.Name) and defaults["crossfade"].id == "CROSSFADE_SECONDS"


# --- errors in the window: at once on stderr, until dismissed or replaced, wrapped ----------

BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")


def _drop_and_fail(viewer, path):
    viewer.input.dropped.append(str(path))
    viewer.tick(1 / 60)
    viewer._future.exception(timeout=120)
    viewer.tick(1 / 60)


def test_errors_reach_on_error_at_once_and_stay_until_dismissed_or_replaced(tmp_path):
    from game.app.viewer import Viewer
    first, second = tmp_path / "first.bvh", tmp_path / "second.bvh"
    for bad in (first, second):
        bad.write_text("HIERARCHY\nROOT Hips\n{\n")
    viewer = Viewer(BOXING, synchronous=True)
    lines = []
    viewer.on_error = lines.append
    try:
        _drop_and_fail(viewer, first)
        assert len(lines) == 1 and lines[0].startswith(f"{first}: ")        # as it is shown
        assert lines[0].endswith(" (still showing the previous model)")
        assert viewer.status == f"error: {lines[0]}"
        for _ in range(3):
            viewer.tick(9.0)                                   # longer than the old 8 s
        assert viewer.status == f"error: {lines[0]}"
        _drop_and_fail(viewer, second)                         # replaced by the next one
        assert len(lines) == 2 and viewer.status == f"error: {lines[1]}" and str(second) in lines[1]
        viewer.input.press("BACKSPACE")                        # app.dismiss
        viewer.tick(1 / 60)
        assert viewer.status == "" and viewer.playback().playing
        viewer.input.press("BACKSPACE")                        # nothing to dismiss: nothing else goes
        viewer.open(BOXING)
        viewer.tick(0.0)
        assert viewer.status.startswith("loading Boxing_Toes.bvh")
    finally:
        viewer.close()


def test_dismiss_is_a_binding():
    from game.ui import bindings
    assert bindings.keys_for("app.dismiss") == ("BACKSPACE",)
    assert bindings.key_label("BACKSPACE") == "Backspace"


def test_wrap_lines_breaks_at_spaces_then_after_slashes_then_anywhere():
    from game.ui.text_layout import wrap_lines

    def measure(text):
        return 10.0 * len(text)                    # 10 pixels a character
    text = ("error: /home/user/assimp/models/X/BCN_Epileptic.X: not a model assimp can read "
            "(still showing the previous model)")
    lines = wrap_lines(text, 200, measure)
    assert all(measure(line) <= 200 for line in lines)
    assert "".join(lines).replace(" ", "") == text.replace(" ", "")     # nothing lost
    assert lines[0] == "error:" and lines[1:3] == ["/home/user/assimp/", "models/X/"]     # after a "/"
    assert lines[-1] == "the previous model)"
    assert wrap_lines("abcdefghij", 35, measure) == ["abc", "def", "ghi", "j"]
    assert wrap_lines("", 100, measure) == [""] and wrap_lines("short", 100, measure) == ["short"]
    assert wrap_lines("wide", 1, measure) == ["w", "i", "d", "e"]        # one character at least


def test_the_status_text_wraps_inside_a_narrow_window_offscreen():
    """The smallest window the layout promises (640x360): the whole error,
    wrapped inside its box, each drawn line within it, lit pixels only there."""
    import numpy as np
    import pyglet

    from components.view.overlays import Overlays
    from game.app import screenshot
    from systems.render import text
    width, height = 640, 360
    window = screenshot.offscreen_window(width, height)
    try:
        text_pass = text.TextPass()
        overlays = Overlays()
        overlays.hud = False                     # only the status: its pixels are the lit ones
        message = ("error: /home/user/assimp/models/X/BCN_Epileptic.X: not a model assimp can "
                   "read (FBX-Parser (TOK_DATA, line 2, col 0) unexpected token, expected TOK_KEY) "
                   "(still showing the previous model)")
        window.switch_to()
        pyglet.gl.glClearColor(0, 0, 0, 1)
        window.clear()
        text_pass.draw(overlays, width, height, "", message)
        box, lines = text_pass.placed.boxes["status"], text_pass.placed.lines["status"]
        assert len(lines) >= 3 and " ".join(lines) == message       # all of it, no line cut
        label = text_pass.status.label
        assert label.text == "\n".join(lines)
        assert 0 < label.content_width <= box.width
        data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data()
        image = np.frombuffer(data.get_data("RGBA", width * 4), np.uint8).reshape(height, width, 4)
        lit = np.argwhere(image[..., :3].max(axis=-1) > 60)
        assert lit.size
        assert box.x - 2 <= lit[:, 1].min() and lit[:, 1].max() <= box.right + 2     # inside its box
    finally:
        window.close()


def test_an_error_escaping_the_window_loop_blames_the_window_and_logs_it(tmp_path, monkeypatch):
    from game.app import cli
    from game.core.errors import ViewerError
    monkeypatch.setenv("VIEWER_LOG_DIR", str(tmp_path))
    monkeypatch.delenv("VIEWER_TRACEBACK", raising=False)

    def loop(model):
        raise TypeError("unsupported operand type(s) for +: 'c_long_Array_5' and 'int'")
    with pytest.raises(ViewerError) as caught:
        cli.window_errors(loop, "/models/BCN_Epileptic.X")
    log = tmp_path / "viewer.log"
    assert caught.value.subject == "window" and "BCN_Epileptic" not in str(caught.value)
    assert caught.value.problem == ("internal error: TypeError: unsupported operand type(s) for +: "
                                    f"'c_long_Array_5' and 'int' (traceback in {log})")
    assert "Traceback (most recent call last)" in log.read_text() and "in loop" in log.read_text()
    assert cli.window_errors(lambda: 0) == 0


def test_the_log_lives_in_the_state_folder_unless_told(tmp_path):
    from game.app import crash_log
    assert crash_log.log_path({"VIEWER_LOG_DIR": str(tmp_path)}) == str(tmp_path / "viewer.log")
    assert crash_log.log_path({"XDG_STATE_HOME": "/state"}) == "/state/skelview/viewer.log"
    home = os.path.expanduser("~")
    assert crash_log.log_path({}) == os.path.join(home, ".local", "state", "skelview", "viewer.log")


def test_an_unwritable_log_is_said_in_the_line(tmp_path, monkeypatch):
    from game.app import crash_log
    blocker = tmp_path / "a file"
    blocker.write_text("")
    monkeypatch.setenv("VIEWER_LOG_DIR", str(blocker))          # a file, not a folder
    try:
        raise OSError("disk on fire")
    except OSError as exc:
        line = crash_log.record("window: on_draw", exc)
    assert line.startswith("window: on_draw: internal error: OSError: disk on fire (traceback not logged: "
                           f"cannot write {blocker / 'viewer.log'}")
    assert "\n" not in line
