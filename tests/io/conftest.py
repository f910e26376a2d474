import pytest

from assimp_choice import CHOICES, using


@pytest.fixture(scope="module", params=CHOICES)
def each_library(request):
    """The module's tests once with the wheel's libassimp, once with the
    system's (skipped where absent): ``pytestmark = pytest.mark.usefixtures("each_library")``."""
    with using(request.param) as choice:
        yield choice
