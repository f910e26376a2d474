"""Which libassimp is chosen: VIEWER_ASSIMP, the wheel found through its
package, never through LD_LIBRARY_PATH or the current folder."""
import os
import shutil

import pytest

from game.core.errors import ModelError
from game.io.assimp import locate

from assimp_choice import require


def test_the_default_is_the_wheel_when_installed():
    require("wheel")
    found = locate.locate("")
    assert found.kind == "wheel" and found.version == "6.0.5"
    assert os.path.basename(found.path).startswith("libassimp") and os.path.isfile(found.path)
    assert "cmeel.prefix" in found.path and found.prefix.endswith("cmeel.prefix")
    assert locate.locate("auto") == found == locate.locate("wheel")


def test_the_wheel_is_found_through_its_package_not_the_search_path(tmp_path, monkeypatch):
    require("wheel")
    real = locate.locate("wheel")
    decoy = tmp_path / "libassimp.so"
    shutil.copy(real.path, decoy)                  # a library in the current folder ...
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("LD_LIBRARY_PATH", str(tmp_path))   # ... and on LD_LIBRARY_PATH
    locate._locate.cache_clear()
    assert locate.locate("wheel").path == real.path
    assert locate.locate("").path == real.path


def test_the_system_library_is_the_linker_cache_one():
    require("system")
    found = locate.locate("system")
    assert found.kind == "system" and "cmeel.prefix" not in found.path
    assert os.path.isfile(found.path) and os.path.realpath(found.path) == found.path


def test_a_path_names_the_library(tmp_path):
    require("wheel")
    link = tmp_path / "libassimp.so"
    link.symlink_to(locate.locate("wheel").path)
    found = locate.locate(str(link))
    assert found.kind == "path" and found.path == locate.locate("wheel").path


@pytest.mark.parametrize("choice, problem", [
    ("/no/such/libassimp.so", "VIEWER_ASSIMP=/no/such/libassimp.so: no such file"),
    ("whee", "VIEWER_ASSIMP=whee: no such file (expected system, wheel or the path"),
])
def test_a_bad_choice_is_one_clear_error(choice, problem):
    with pytest.raises(ModelError) as info:
        locate.locate(choice)
    assert str(info.value).startswith("libassimp: ") and problem in str(info.value)
    assert "\n" not in str(info.value)


def test_no_wheel_and_no_system_library_says_what_to_install(monkeypatch):
    monkeypatch.setattr(locate, "_wheel", lambda search_path: None)
    monkeypatch.setattr(locate, "_system", lambda: None)
    locate._locate.cache_clear()
    try:
        with pytest.raises(ModelError, match="no libassimp found: the cmeel-assimp package is "
                                             "not installed .*pip install cmeel-assimp==6.0.5"):
            locate.locate("")
        with pytest.raises(ModelError, match="VIEWER_ASSIMP=system, but no system libassimp .*"
                                             "apt-get install libassimp5"):
            locate.locate("system")
        with pytest.raises(ModelError, match="VIEWER_ASSIMP=wheel, but the cmeel-assimp"):
            locate.locate("wheel")
    finally:
        locate._locate.cache_clear()


def test_the_setting_is_read_from_the_environment(monkeypatch):
    monkeypatch.setenv("VIEWER_ASSIMP", "  system ")
    assert locate.setting() == "system"
    monkeypatch.delenv("VIEWER_ASSIMP")
    assert locate.setting() == ""


@pytest.mark.parametrize("name, version", [
    ("libassimp.so.5.2.4", "5.2.4"), ("libassimp.so.6.0.5", "6.0.5"),
    ("libassimp.6.0.5.dylib", "6.0.5"), ("libassimp.so", ""), ("libassimp.so.5", "5"),
])
def test_versions_in_file_names(name, version):
    assert locate._version_in_name(name) == version
