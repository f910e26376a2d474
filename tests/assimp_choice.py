"""Run tests against each libassimp the machine has: the cmeel-assimp wheel's
(``VIEWER_ASSIMP=wheel``, always installed by ./run.sh) and the system's
(``VIEWER_ASSIMP=system``: Debian/Ubuntu's libassimp5, installed by
./test.sh where apt-get can).  A library that is absent skips its half with a
reason naming what to install."""
from __future__ import annotations

import contextlib

import pytest

from game.io.assimp import locate
from game.io.worker import process as import_worker

CHOICES = ("wheel", "system")
_INSTALL = {"wheel": f"pip install {locate.WHEEL_PIN} (./run.sh does)",
            "system": f"Debian/Ubuntu: apt-get install {locate.SYSTEM_PACKAGE} (./test.sh does)"}


def require(choice: str) -> None:
    """Skip the calling test unless the ``choice`` library is installed."""
    if not locate.present(choice):
        pytest.skip(f"no {choice} libassimp on this machine: {_INSTALL[choice]}")


@contextlib.contextmanager
def using(choice: str):
    """``VIEWER_ASSIMP=choice`` for the block; the process-wide import worker
    is replaced on entry and exit, so loads inside use that library."""
    require(choice)
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(locate.ENV, choice)
        import_worker.worker().stop()
        try:
            yield choice
        finally:
            import_worker.worker().stop()
    import_worker.worker().stop()
