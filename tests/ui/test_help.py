"""The help overlay's text and the README's Controls table come from the
binding table (game/ui/help.py, scripts/controls_table.py), and README.md
holds exactly the generated table."""
import importlib.util
import pathlib
import subprocess
import sys

from game.ui import bindings, help
from game.ui.help import HELP

ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
SCRIPT = ROOT / "scripts" / "controls_table.py"


def _script():
    spec = importlib.util.spec_from_file_location("controls_table", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_help_is_one_line_per_row_of_the_table():
    rows = bindings.rows()
    assert HELP == [(row.label, row.help) for row in rows]
    assert all(isinstance(k, str) and isinstance(w, str) and k and w for k, w in HELP)
    listed = {action for row in rows for action in row.actions}
    assert listed == {b.action for b in bindings.BINDINGS}          # every binding is in the help


def test_help_names_every_key():
    text = "\n".join(keys for keys, _ in HELP)
    for b in bindings.BINDINGS:
        if b.device == "key":
            for key in b.keys:
                bare = bindings.key_label(key.split("+")[-1])
                assert bare in text, (b.action, key)


def test_help_fits_the_renderers_two_columns():
    """systems/render/text.py: two columns of ``f"{keys:<20} {what}"``, 630
    pixels wide at 9 pt monospace, 17 pixels a line, in a 720-pixel window."""
    half = (len(HELP) + 1) // 2
    assert 17 * half + 26 <= 720 - 40
    assert max(len(keys) for keys, _ in HELP) <= 20                 # the key column lines up
    assert max(len(f"{keys:<20} {what}") for keys, what in HELP) <= 86


def test_the_help_keeps_what_the_hand_written_one_said():
    lines = dict(HELP)
    assert lines["Space"] == "pause / play"
    assert lines["Up / Down, + / -"] == "speed up / down (through zero to reverse)"
    assert lines["Ctrl+Up / Down"] == "select the parent / first child joint"
    assert lines["H, F1"] == "this help"
    assert lines["right drag"] == "fly: look around; orbit / follow: orbit"
    assert lines["drop a file"].startswith("open it")


def test_the_readme_holds_the_generated_controls_table():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert _script().readme_table(readme) == help.controls_table(), \
        "README.md's Controls table is stale: run .venv/bin/python scripts/controls_table.py --write"


def test_the_script_prints_the_table():
    out = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True, check=True,
                         cwd=ROOT / "scripts").stdout
    assert out == help.controls_table() + "\n"


def test_the_script_replaces_only_the_table():
    script = _script()
    text = "# x\n\n## Controls\n\nprose\n\n| a | b |\n|---|---|\n| old | row |\n\nmore prose\n\n## Next\n"
    updated = script.with_table(text, "| keys | what |\n|---|---|\n| K | new |")
    assert updated == ("# x\n\n## Controls\n\nprose\n\n| keys | what |\n|---|---|\n| K | new |\n\n"
                       "more prose\n\n## Next\n")
    assert script.readme_table(updated) == "| keys | what |\n|---|---|\n| K | new |"


def test_the_controls_table_is_markdown_with_one_row_per_line():
    lines = help.controls_table().split("\n")
    assert lines[:2] == ["| keys | what they do |", "|---|---|"]
    assert len(lines) == 2 + len(bindings.rows())
    assert all(line.startswith("| ") and line.endswith(" |") and line.count(" | ") == 1
               for line in lines[2:])


def test_numbers_in_the_texts_are_the_codes():
    """The help names the speed step, the crossfade lengths and the crowd step
    the code uses (game/anim/clock.py, game/anim/crossfade.py, bindings.CROWD_STEP)."""
    from game.anim import crossfade, frame_grid
    assert bindings.binding("playback.faster").doc == \
        f"speed up / down in steps of {frame_grid.SPEED_STEP:g}x, through zero to reverse"
    assert bindings.binding("clip.crossfade").help == \
        "crossfade length: " + ", ".join(f"{s:g}" + (" (cut)" if s == 0 else "") for s in crossfade.CYCLE) + " s"
    assert bindings.binding("app.crowd_add").help == f"remove / add {bindings.CROWD_STEP} characters (a crowd)"
    lines = dict(HELP)                                   # and they read as they always did
    assert lines["O"] == "crossfade length: 0 (cut), 0.1, 0.25, 0.5, 1 s"
    assert lines[", / ."] == "remove / add 10 characters (a crowd)"
