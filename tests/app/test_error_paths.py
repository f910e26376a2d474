"""Errors of the application: each of its own kind, raised as built (never
rebuilt from its text), one line for the user; and constants written once."""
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
