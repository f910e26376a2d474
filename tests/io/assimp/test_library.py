"""Opening libassimp: version, the layout checked on the real library by the
probe file, one clear error naming the library when it does not fit."""
import dataclasses
import json
import subprocess
import sys

import pytest

from game.core.errors import ModelError
from game.io.assimp import abi, locate, probe
from game.io.assimp import library as library_module

from assimp_choice import CHOICES, require

ROOT = __file__.rsplit("/tests/", 1)[0]


@pytest.fixture(params=CHOICES)
def lib(request, monkeypatch):
    require(request.param)
    monkeypatch.setenv("VIEWER_ASSIMP", request.param)
    return library_module.library()


def test_each_library_opens_with_its_checked_layout(lib):
    assert probe.layout_problem(lib) is None
    major_minor = lib.version[:2]
    if lib.located.kind == "wheel":
        assert lib.version == (6, 0, 5)
        assert (lib.layout.vector_key_stride, lib.layout.quat_key_stride) == (24, 32)
    else:
        assert major_minor in ((5, 1), (5, 2), (5, 3), (5, 4), (6, 0))
    described = lib.describe()
    assert described.startswith("libassimp %d.%d.%d (" % lib.version) and lib.located.path in described


@pytest.mark.parametrize("version, quat", [
    ((5, 1, 0), 24), ((5, 2, 4), 24), ((5, 3, 1), 24), ((5, 4, 2), 24), ((5, 4, 3), 32),
    ((6, 0, 0), 32), ((6, 0, 5), 32)])
def test_the_known_layouts(version, quat):
    layout = abi.layout_for(version)
    assert layout.quat_key_stride == quat and layout.vector_key_stride == 24


@pytest.mark.parametrize("version", [(4, 1, 0), (5, 0, 1), (6, 1, 0), (9, 1, 1)])
def test_unknown_versions_have_no_layout(version):
    assert abi.layout_for(version) is None


def test_an_unknown_version_is_refused_naming_the_library(lib, monkeypatch):
    monkeypatch.setattr(library_module.Library, "_read_version", lambda self: (9, 1, 1))
    with pytest.raises(ModelError) as info:
        library_module.Library(lib.located)
    message = str(info.value)
    assert message.startswith(f"libassimp 9.1.1 ({lib.located.path}): unknown libassimp version")
    assert "supported: 5.1-5.4, 6.0" in message and "\n" not in message


def test_a_wrong_key_stride_is_caught_by_the_probe(lib, monkeypatch):
    """A version table that is wrong for the library (as it was for 5.3.0-5.4.2)
    fails at open, naming the library, its version and the stride."""
    wrong = 24 if lib.layout.quat_key_stride == 32 else 32
    right = lib.layout.quat_key_stride
    monkeypatch.setattr(abi, "layout_for",
                        lambda v: dataclasses.replace(lib.layout, quat_key_stride=wrong))
    with pytest.raises(ModelError) as info:
        library_module.Library(lib.located)
    message = str(info.value)
    version = "%d.%d.%d" % lib.version
    assert message.startswith(f"libassimp {version} ({lib.located.path}): its struct layout is not")
    assert f"aiQuatKey (rotation) of probe_arm: the keys are {right} bytes apart, " \
           f"the viewer reads {wrong}" in message


def test_a_wrong_bone_struct_is_caught(lib, monkeypatch):
    """pyassimp 5.2.5's own Bone (no mArmature/mNode) reads the weights wrong."""
    monkeypatch.setattr(lib.structs, "FixedBone", lib.structs.Bone)
    problem = probe.layout_problem(lib)
    assert problem is not None and problem.startswith("aiBone.")


def test_the_probe_is_a_valid_gltf_with_known_values():
    document = json.loads(probe.probe_gltf())
    assert document["asset"]["version"] == "2.0"
    assert [n["name"] for n in document["nodes"]] == ["probe_root", "probe_hip", "probe_arm",
                                                       "probe_mesh"]
    assert len(document["accessors"]) == 12 and document["buffers"][0]["uri"].startswith("data:")


def test_opening_does_not_import_the_pyassimp_package():
    """pyassimp's __init__ searches the current folder and LD_LIBRARY_PATH for a
    library and fails where no system one is installed: only its structs are used."""
    require("wheel")
    code = ("import sys; from game.io.assimp.library import library; "
            "print(library().describe()); print('pyassimp' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         env={"PATH": "/usr/bin:/bin", "VIEWER_ASSIMP": "wheel"}, check=True)
    described, imported = out.stdout.split("\n")[:2]
    assert described.startswith("libassimp 6.0.5 (cmeel-assimp wheel: ") and imported == "False"


def test_a_library_that_cannot_be_opened_is_one_error(tmp_path):
    fake = tmp_path / "libassimp.so.6.0.5"
    fake.write_bytes(b"not a shared library")
    with pytest.raises(ModelError) as info:
        library_module.Library(locate.locate(str(fake)))
    assert str(info.value).startswith(f"libassimp ({fake}): cannot be opened: ")
