import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from model_files import require_models  # noqa: E402


@pytest.fixture
def models():
    """Folder of the assimp test models (package assimp-testmodels, installed by ./test.sh),
    found by tests/model_files.py; the test skips when there is none."""
    return require_models()


@pytest.fixture
def world():
    """A fresh, uniquely named esper world with the real systems."""
    from game.app.world import World
    w = World()
    yield w
    w.close()


@pytest.fixture
def reference_world():
    """A fresh world running the plain numpy systems."""
    from game.app.world import World
    w = World(reference=True)
    yield w
    w.close()


@pytest.fixture(scope="session", autouse=True)
def _model_cache_in_a_temporary_folder(tmp_path_factory):
    """The model cache (game/io/cache/) of every test and of every
    process a test starts lives in a per-session temporary folder, never in
    the user's own cache."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("VIEWER_CACHE_DIR", str(tmp_path_factory.mktemp("model-cache")))
        yield


@pytest.fixture(autouse=True)
def _no_model_cache_where_imports_are_counted(request, monkeypatch):
    """test_long_session counts the imports and shared-memory mappings of
    repeated loads of one file through the worker: no cache there."""
    if request.module.__name__.endswith("test_long_session"):
        monkeypatch.setenv("VIEWER_NO_CACHE", "1")
