"""The import worker: crash, timeout and out-of-memory in the importer become
one clear error naming the file, and the next import works again."""
import os
import signal

import pytest

from game.anim.clip_library import ClipLibrary, attached
from game.core.errors import ModelError
from game.io.worker import transport
from game.io.worker.process import ImportWorker

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")

HUGE_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  End Site
  {
    OFFSET 0 1 0
  }
}
MOTION
Frames: 400000000
Frame Time: 0.5
0 0 0 0 0 0
"""


@pytest.fixture
def worker():
    w = ImportWorker()
    yield w
    w.stop()


def test_loads_through_the_worker(worker):
    model = worker.load(BVH)
    assert model.skeleton.count == 38 and isinstance(attached(model), ClipLibrary)   # packed in the worker
    assert model.clips[0].rotation.values.shape == (85312, 4)
    again = worker.load(BVH)                      # the same warm worker
    assert (again.clips[0].rotation.values == model.clips[0].rotation.values).all()


def test_a_crash_is_one_error_and_the_worker_comes_back(worker):
    worker.wait_ready()
    pid = worker.process.pid
    os.kill(pid, signal.SIGSTOP)                  # hold it so the request is surely pending
    worker.request(BVH)
    os.kill(pid, signal.SIGSEGV)                  # a real segfault of the importer process
    os.kill(pid, signal.SIGCONT)
    with pytest.raises(ModelError, match=r"crashed \(SIGSEGV\)") as info:
        worker.result(BVH)
    assert BVH in str(info.value)
    assert worker.load(BVH).skeleton.count == 38  # a new worker
    assert worker.process.pid != pid


def test_a_timeout_stops_the_import(worker):
    worker.time_limit = 0.001
    with pytest.raises(ModelError, match="took longer than 0.001 s"):
        worker.load(BVH)
    worker.time_limit = 60
    assert worker.load(BVH).skeleton.count == 38


def test_out_of_memory_is_reported(tmp_path):
    path = tmp_path / "huge.bvh"
    path.write_text(HUGE_BVH)
    w = ImportWorker(memory_limit=700 * 2 ** 20)
    try:
        with pytest.raises(ModelError, match="ran out of memory while importing") as info:
            w.load(str(path))
        assert "huge.bvh" in str(info.value)
        assert w.load(BVH).skeleton.count == 38
    finally:
        w.stop()


def test_file_errors_pass_through(worker, tmp_path):
    bad = tmp_path / "bad.fbx"
    bad.write_bytes(b"nonsense " * 100)
    with pytest.raises(ModelError, match="not a model assimp can read") as info:
        worker.load(str(bad))
    assert str(bad) in str(info.value)


def test_hand_over_files_of_dead_workers_are_removed(tmp_path):
    """A viewer killed between the worker's reply and reading it leaves a
    file in /dev/shm; the next worker removes those of dead writers."""
    folder = transport.shared_dir()
    stale = os.path.join(folder, f"{transport.PREFIX}999999999-test")
    with open(stale, "wb") as handle:
        handle.write(b"x" * 100)
    w = ImportWorker()
    try:
        w.wait_ready()
        assert not os.path.exists(stale)
    finally:
        w.stop()


def test_the_worker_runs_from_the_project_root():
    """The child is started as ``python -m <CHILD>`` in ROOT: ROOT is the
    project root and CHILD a module there."""
    from game.io.worker import process
    assert os.path.samefile(process.ROOT, ROOT)
    assert os.path.isfile(os.path.join(ROOT, *process.CHILD.split(".")) + ".py")


def test_the_worker_says_which_library_it_opened(worker):
    worker.wait_ready()
    assert worker.library.startswith("libassimp ") and worker.library_problem == ""


def test_a_library_that_cannot_be_found_fails_every_load_clearly(worker, monkeypatch):
    monkeypatch.setenv("VIEWER_ASSIMP", "/no/such/libassimp.so")
    worker.wait_ready()
    assert worker.library == "" and "VIEWER_ASSIMP=/no/such/libassimp.so: no such file" in \
        worker.library_problem
    with pytest.raises(ModelError) as info:
        worker.load(BVH)
    assert str(info.value) == ("libassimp: VIEWER_ASSIMP=/no/such/libassimp.so: no such file "
                               "(expected system, wheel or the path of a libassimp shared library)")


def test_a_new_choice_of_library_replaces_the_worker(worker, monkeypatch):
    pytest.importorskip("assimp_choice").require("system")
    monkeypatch.setenv("VIEWER_ASSIMP", "wheel")
    worker.load(BVH)
    first = worker.process.pid
    assert "cmeel-assimp wheel" in worker.library
    monkeypatch.setenv("VIEWER_ASSIMP", "system")
    worker.load(BVH)
    assert worker.process.pid != first and "system library" in worker.library
