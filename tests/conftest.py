import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

MODELS = "/usr/share/assimp/models"


@pytest.fixture
def models():
    """Folder of the Debian package assimp-testmodels (installed by ./test.sh)."""
    if not os.path.isdir(MODELS):
        pytest.fail(f"{MODELS} is missing: install the Debian package assimp-testmodels (./test.sh does)")
    return MODELS


@pytest.fixture
def world():
    """A fresh, uniquely named esper world with the real systems."""
    from game.world import World
    w = World()
    yield w
    w.close()


@pytest.fixture
def reference_world():
    """A fresh world running the plain numpy systems."""
    from game.world import World
    w = World(reference=True)
    yield w
    w.close()
