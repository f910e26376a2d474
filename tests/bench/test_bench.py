"""The benchmark's baselines compute the same poses as the viewer (so the
comparison is fair), and its commands run.  No timing is asserted here."""
import json
import os
import subprocess
import sys

import esper
import pytest

from game.app.world import World
from game.bench import naive as bench_naive
from game.io.load import load_model

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")


def test_naive_baseline_matches_the_systems():
    model = load_model(BVH)
    times = [0.0, 1.3, 7.77]
    world = World()
    try:
        for t in times:
            world.spawn(model, seconds=t, speed=0.0)
        world.step(0.0)
        ours = next(iter(world.store)).world[:, :, :3, 3]
    finally:
        world.close()
    esper.switch_world("naive-test")
    try:
        esper.add_processor(bench_naive.NaiveAnimation(), priority=2)
        esper.add_processor(bench_naive.NaiveHierarchy(), priority=1)
        characters = [bench_naive.spawn(model, 0, t) for t in times]
        esper.process(0.0)
        for k, character in enumerate(characters):
            assert bench_naive.world_positions(character) == pytest.approx(ours[k], abs=1e-6)
    finally:
        esper.switch_world("default")
        esper.delete_world("naive-test")


def test_crowd_json_command():
    out = subprocess.run([sys.executable, "-m", "game.bench", "crowd", "--characters", "3",
                          "--frames", "2", "--json", BVH], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["characters"] == 3 and data["joints"] == 3 * 38
    assert data["ms_per_update"] > 0 and data["joints_per_second"] > 0


def test_render_command_measures_the_ghosts_beside_the_frame_without():
    fbx = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")
    out = subprocess.run([sys.executable, "-m", "game.bench", "render", fbx, "--characters", "1",
                          "--frames", "2", "--size", "200x150"], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    header = next(line for line in lines if line.startswith("characters"))
    assert [cell.strip() for cell in header.split("|")][3:6] == ["frame ms", "30 FPS", "ghosts ms"]
    row = next(line for line in lines if line.split("|")[0].strip() == "1")
    frame, ghosts, ratio = (float(row.split("|")[k]) for k in (3, 5, 6))
    assert frame > 0 and ghosts > 0 and ratio == pytest.approx(ghosts / frame, abs=0.01)
    assert any(line.startswith("target: 20 ghosts within 2x of none at 1 character(s): ") for line in lines)
