"""The kernels switch (game/anim/backend.py) and the job that flips it
(game/anim/warm.py): numpy twins until the compiled kernels are ready, then
the kernels, for worlds made before the switch too; the numpy path never
imports numba; a failed compile stays on numpy and says so.

The "ready" state is driven directly (``warm.load``, ``backend.begin`` /
``fail``); dt is explicit; nothing sleeps.
"""
import os
import subprocess
import sys

import numpy as np
import pytest

from game.anim import backend, posing, warm
from game.app.world import World

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")
KERNELS = ("sample_vectors", "sample_rotations", "sample_vectors_aligned", "sample_rotations_aligned",
           "fill_constant", "propagate", "advance")


@pytest.fixture(scope="module")
def mocap():
    from game.io.load import load_model
    return load_model(BVH)


@pytest.fixture
def switch():
    """The switch off (numpy) and no background job, at the start and again at the end of the test."""
    warm.reset()
    yield backend
    warm.reset()


def _pose(model, reference):
    """World matrices of the model at three times through posing.pose (``reference`` as given)."""
    group = posing.pose_at(model, 0, [0.0, 0.37, 2.5])          # the switch's choice
    posing.pose(group, reference=reference)
    return group.world.copy()


def test_the_switch_runs_numpy_until_ready_then_the_kernels(switch, mocap):
    assert switch.kernels_for(None) is None and switch.status() == backend.IDLE
    numpy_pose, compiled_pose = _pose(mocap, True), _pose(mocap, False)
    assert not np.array_equal(numpy_pose, compiled_pose)       # the two paths are told apart ...
    assert np.allclose(numpy_pose, compiled_pose, atol=1e-5)   # ... and agree
    assert np.array_equal(_pose(mocap, None), numpy_pose)      # not ready: numpy
    warm.load()
    assert switch.ready() and switch.kernels_for(None) is switch.require()
    assert np.array_equal(_pose(mocap, None), compiled_pose)   # ready: the kernels
    assert switch.kernels_for(True) is None                    # reference=True stays numpy


def _stepped(model, reference, flip_after=None):
    """World matrices after 3 steps of 1/120 s of two characters; ``flip_after``
    steps, the switch is turned on (warm.load)."""
    world = World(reference=reference)
    try:
        world.spawn(model, seconds=0.2)
        world.spawn(model, seconds=1.7, speed=-0.5)
        for step in range(3):
            if step == flip_after:
                warm.load()
            world.step(1 / 120)
        return next(iter(world.store)).world.copy()
    finally:
        world.close()


def test_a_world_made_before_the_switch_flips_runs_the_kernels_after(switch, mocap):
    numpy_world = _stepped(mocap, True)
    assert np.array_equal(_stepped(mocap, None), numpy_world)           # numpy all along
    switch.reset()
    mixed = _stepped(mocap, None, flip_after=2)                         # numpy, numpy, kernels
    switch.reset()
    compiled = _stepped(mocap, False)                                   # the step after the switch
    assert np.array_equal(mixed, compiled) and not np.array_equal(mixed, numpy_world)
    assert np.allclose(mixed, numpy_world, atol=1e-5)


def test_reference_true_worlds_never_switch(switch, mocap):
    numpy_world = _stepped(mocap, True)
    assert np.array_equal(_stepped(mocap, True, flip_after=0), numpy_world)


_NO_NUMBA = """
import sys
sys.path.insert(0, {root!r})
import numpy as np
from game.io.load import load_model
from game.app.world import World
from game.app import viewer                                 # the window's own modules
from game.analysis.framing import skeleton_bounds
from game.anim.clip_library import ClipLibrary
from game.anim import posing
model = load_model({path!r})
world = World(dtype=np.float32)
world.spawn(model)
world.step(1 / 120)
skeleton_bounds(model, ClipLibrary.for_model(model), 0)
posing.pose_at(model, 0, [0.5, 1.0])
print(sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite') or m == 'game.anim.kernels'))
"""


def test_the_numpy_path_imports_no_numba():
    code = _NO_NUMBA.format(root=ROOT, path=BVH)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, VIEWER_NO_CACHE="1"))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", out.stdout


def _signature_counts():
    kernels = backend.require()
    return {name: len(getattr(kernels, name).signatures) for name in KERNELS}


def test_the_warm_up_covers_every_signature_a_viewer_calls(switch, mocap):
    """After warm.load nothing the viewer runs compiles a new signature (which
    would stall a frame): float32 characters, float64 framing, both kinds of tracks."""
    from game.analysis.framing import skeleton_bounds
    from game.anim.clip_library import ClipLibrary
    from game.io.load import load_model
    warm.load()
    before = _signature_counts()
    assert all(before.values())
    for model in (mocap, load_model(FBX)):                  # uneven (BVH) and aligned (FBX) tracks
        world = World(dtype=np.float32)
        try:
            world.spawn(model)
            world.spawn(model, clip=len(model.clips))            # and the rest pose
            world.step(1 / 120)
        finally:
            world.close()
        skeleton_bounds(model, ClipLibrary.for_model(model), 0)
    assert _signature_counts() == before


def test_the_background_job_compiles_in_a_child_then_flips(switch):
    assert switch.begin() and switch.note() == backend.COMPILING_NOTE
    assert not switch.begin()                                # one job per process
    warm.compile_and_load()                                  # the thread's work, here
    assert switch.ready() and switch.note() is None


def test_a_failed_compile_stays_on_numpy_and_says_so(switch, mocap, capsys):
    switch.begin()
    warm.compile_and_load((sys.executable, "-c", "import sys; sys.exit('numba: not installed')"))
    assert switch.status() == backend.FAILED and switch.kernels_for(None) is None
    assert switch.note() == backend.FAILED_NOTE
    err = capsys.readouterr().err.strip()
    assert err.startswith("main.py: compiled kernels unavailable, staying on numpy: ")
    assert "exited with status 1: numba: not installed" in err and "\n" not in err
    assert np.array_equal(_pose(mocap, None), _pose(mocap, True))


def test_loading_the_kernels_keeps_no_garbage_alive():
    """Cyclic garbage that exists while the kernels load is still collected
    afterwards (a frozen heap kept an old model's import mapping for good)."""
    import gc
    import weakref

    class Node:
        pass
    node = Node()
    node.loop = node
    alive = weakref.ref(node)
    del node
    warm._without_collection_pauses(lambda: None)
    gc.collect()
    assert alive() is None
