import pytest

from game.io.worker import process as import_worker

from assimp_choice import CHOICES, using


@pytest.fixture(scope="module", params=CHOICES)
def each_library(request):
    """The module's tests once with the wheel's libassimp, once with the
    system's (skipped where absent): ``pytestmark = pytest.mark.usefixtures("each_library")``."""
    with using(request.param) as choice:
        yield choice


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """A model cache of the test's own (VIEWER_NO_CACHE unset)."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("VIEWER_CACHE_DIR", str(folder))
    monkeypatch.delenv("VIEWER_NO_CACHE", raising=False)
    return folder


@pytest.fixture
def imports(monkeypatch):
    """The files sent to the import worker (the real one runs)."""
    sent = []
    original = import_worker.ImportWorker.request

    def counting(self, path):
        sent.append(path)
        return original(self, path)

    monkeypatch.setattr(import_worker.ImportWorker, "request", counting)
    return sent
