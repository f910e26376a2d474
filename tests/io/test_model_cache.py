"""The model cache (game/io/cache/) on real files, without a window.

Every load here is real: the first open of a file goes through the import
worker (counted by wrapping ``ImportWorker.request``, which still runs), the
second comes from the cache, and the two Models are compared field by field,
every array exactly.
"""
import dataclasses
import os
import shutil
import struct

import numpy as np
import pytest

from game.anim.clip_library import ClipLibrary, attached
from game.core import model as model_module
from game.core.errors import ModelError
from game.io.cache import codec, container, fingerprint
from game.io.cache import entry as cache_entry
from game.io.cache import store as model_cache
from game.io.load import load_model
from game.io.worker import process as import_worker

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")
REAL_FILES = [
    BVH,                                          # mocap: 38 joints, 2752 frames
    "FBX/animation_with_skeleton.fbx",            # skinned mesh, 14 bones
    "glTF2/simple_skin/simple_skin.gltf",         # skinned glTF
    "Collada/box_nested_animation.dae",
    "X/BCN_Epileptic.X",                          # 3 skinned meshes
    "ASE/MotionCaptureROM.ase",                   # warnings, non-uniform rest scale
    "glTF2/BoxTextured-glTF/BoxTextured.gltf",    # an external texture
]


def real(models, name):
    return name if os.path.isabs(name) else os.path.join(models, name)


def entries(folder):
    return sorted(p for p in os.listdir(folder) if p.endswith(".model")) if os.path.isdir(folder) else []


# ---------------------------------------------------------------- comparing

def assert_same(a, b, where="model"):
    """``a`` and ``b`` are equal all the way down: same types, every
    dataclass field and object attribute, arrays of the same dtype and shape
    with identical bytes (NaN and -0.0 included), floats by repr."""
    assert type(a) is type(b), f"{where}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, np.ndarray):
        assert (a.dtype, a.shape) == (b.dtype, b.shape), f"{where}: {a.dtype}{a.shape} != {b.dtype}{b.shape}"
        assert np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes(), f"{where}: values differ"
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), f"{where}: length {len(a)} != {len(b)}"
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{k}]")
    elif isinstance(a, dict):
        assert sorted(a) == sorted(b), f"{where}: keys differ"
        for k in a:
            assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (float, np.floating)):
        assert repr(a) == repr(b), f"{where}: {a!r} != {b!r}"
    elif hasattr(a, "__dict__"):
        assert_same(vars(a), vars(b), where)
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def assert_same_load(a, b):
    """Two loaded models are the same: the models (:func:`assert_same`) and
    the ClipLibraries attached to them (what makes a load ready to play)."""
    assert_same(a, b, "model")
    assert_same(attached(a), attached(b), "model.library")


def test_the_comparison_notices_a_changed_field(models):
    original = load_model(BVH)
    copy = load_model(BVH)
    assert_same_load(original, copy)
    copy.clips[0].rotation.values = copy.clips[0].rotation.values.copy()
    copy.clips[0].rotation.values[5, 2] = np.nextafter(copy.clips[0].rotation.values[5, 2], 2)
    with pytest.raises(AssertionError, match=r"clips\[0\]\.rotation\.values"):
        assert_same_load(original, copy)
    copy = load_model(BVH)
    attached(copy).durations = attached(copy).durations.astype(np.float32)
    with pytest.raises(AssertionError, match=r"library"):
        assert_same_load(original, copy)


# ---------------------------------------------------------------- round trip

@pytest.mark.parametrize("name", REAL_FILES, ids=os.path.basename)
def test_second_open_is_the_same_model_without_an_import(models, cache_dir, imports, name):
    path = real(models, name)
    first = load_model(path)
    assert len(imports) == 1 and len(entries(cache_dir)) == 1
    second = load_model(path)
    assert len(imports) == 1, "the second open went to the importer"
    assert second is not first and attached(second) is not None
    assert_same_load(first, second)
    assert_same(ClipLibrary(first), attached(second), "rebuilt library")


def test_every_model_field_is_stored(models, cache_dir):
    """Each dataclass field of a loaded model is in the entry (nothing relies
    on a default), and the ClipLibrary attached to the model (no field of
    it) is stored beside the model's tree."""
    path = real(models, "FBX/animation_with_skeleton.fbx")
    model = load_model(path)
    tree = codec.encode(model, codec.Arrays())
    assert set(tree["f"]) == {f.name for f in dataclasses.fields(model)}
    for kind, node in (("Skeleton", tree["f"]["skeleton"]), ("Mesh", tree["f"]["meshes"][0]),
                       ("Clip", tree["f"]["clips"][0]), ("Material", tree["f"]["materials"][0])):
        cls = getattr(model_module, kind)
        assert node["@c"] == f"model.{kind}" and set(node["f"]) == {f.name for f in dataclasses.fields(cls)}
    key = fingerprint.file_key(path)
    stored = cache_entry.read_entry(model_cache.entry_path(str(cache_dir), key), key, os.path.dirname(path))
    assert isinstance(attached(stored), ClipLibrary)


def test_values_it_cannot_store_are_refused_not_dropped(tmp_path):
    model = load_model(BVH)
    model.warnings = [object()]
    with pytest.raises(TypeError, match="cannot cache"):
        cache_entry.write_entry(str(tmp_path / "x.model"), "k" * 64, model, ROOT)
    assert os.listdir(tmp_path) == []


def test_a_library_it_cannot_store_is_rebuilt_on_each_hit(cache_dir, imports):
    model = load_model(BVH)
    key = fingerprint.file_key(BVH)
    attached(model).not_storable = lambda: None
    os.makedirs(cache_dir, exist_ok=True)
    entry = model_cache.entry_path(str(cache_dir), key)
    cache_entry.write_entry(entry, key, model, os.path.dirname(BVH))
    assert attached(cache_entry.read_entry(entry, key, os.path.dirname(BVH))) is None
    again = load_model(BVH)
    assert len(imports) == 1 and attached(again) is not None    # the first load only
    assert_same(ClipLibrary(again), attached(again))


def test_shared_arrays_stay_shared(cache_dir):
    load_model(BVH)
    model = load_model(BVH)
    rotation = attached(model).animated[0][1]
    assert rotation.values is model.clips[0].rotation.values
    assert rotation.values.flags.writeable


# ---------------------------------------------------------------- keys

def test_a_rewritten_file_is_a_miss_with_a_new_entry(cache_dir, imports, tmp_path):
    path = tmp_path / "walk.bvh"
    shutil.copy(BVH, path)
    before = load_model(str(path))
    text = path.read_text()
    head, motion = text.split("MOTION\n")
    lines = motion.splitlines()
    first_frame = lines[2].split()
    first_frame[0] = str(float(first_frame[0]) + 100.0)      # root x of frame 0, +100
    path.write_text(head + "MOTION\n" + "\n".join(lines[:2] + [" ".join(first_frame)] + lines[3:]) + "\n")
    after = load_model(str(path))
    assert len(imports) == 2 and len(entries(cache_dir)) == 2
    moved = after.clips[0].translation.values[0, 0] - before.clips[0].translation.values[0, 0]
    assert moved == pytest.approx(100.0)
    load_model(str(path))
    assert len(imports) == 2


def test_the_key_is_the_content_not_the_path(cache_dir, imports, tmp_path):
    load_model(BVH)
    elsewhere = tmp_path / "other" / "renamed.bvh"
    elsewhere.parent.mkdir()
    shutil.copy(BVH, elsewhere)
    assert fingerprint.file_key(str(elsewhere)) == fingerprint.file_key(BVH)
    copy = load_model(str(elsewhere))
    assert len(imports) == 1 and copy.source == "renamed.bvh"


def test_the_key_covers_the_loader_and_its_options(monkeypatch):
    key = fingerprint.file_key(BVH)
    salt = fingerprint.salt()
    assert len(key) == 64 and b"flags=" in salt and b"sources " in salt and b"assimp " in salt
    try:
        with monkeypatch.context() as patch:
            patch.setattr(fingerprint, "LOADER_VERSION", fingerprint.LOADER_VERSION + 1)
            fingerprint._salt.cache_clear()
            assert fingerprint.file_key(BVH) != key
    finally:
        fingerprint._salt.cache_clear()
    assert fingerprint.file_key(BVH) == key


def _our_imports(module: str) -> set[str]:
    """The modules of ours (game.*, packages left out) that ``module`` imports anywhere."""
    import ast

    def source(name):
        return os.path.join(ROOT, *name.split(".")) + ".py"

    found = set()
    for node in ast.walk(ast.parse(open(source(module)).read())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names = [f"{node.module}.{alias.name}" for alias in node.names] + [node.module]
        else:
            continue
        found.update(name for name in names if name.startswith("game.") and os.path.isfile(source(name)))
    return found


def test_the_key_covers_every_module_that_shapes_the_model():
    """The fingerprinted sources are, by module name, exactly the modules a
    load runs to build what is returned or stored: the worker's side (read,
    sanitise, pack, hand over) and the cache's, with all they import."""
    import importlib.util
    todo, closure = ["game.io.worker.child", "game.io.cache.store"], set()
    while todo:
        module = todo.pop()
        if module not in closure:
            closure.add(module)
            todo += sorted(_our_imports(module))
    assert set(fingerprint.SOURCES) == closure
    assert all(importlib.util.find_spec(name).origin.endswith(".py") for name in fingerprint.SOURCES)


def test_errors_are_never_cached(cache_dir, imports, tmp_path):
    path = tmp_path / "bad.fbx"
    path.write_bytes(b"this is not a model at all\n" * 10)
    for attempt in (1, 2):
        with pytest.raises(ModelError, match="not a model assimp can read"):
            load_model(str(path))
        assert len(imports) == attempt
    assert entries(cache_dir) == []


def test_a_file_changed_during_its_import_is_not_stored(cache_dir, tmp_path):
    path = tmp_path / "walk.bvh"
    shutil.copy(BVH, path)
    model, pending = model_cache.lookup(str(path))
    assert model is None and pending is not None
    imported = import_worker.load(str(path))
    with open(path, "a") as handle:
        handle.write("\n")
    assert not model_cache.store(pending, imported)
    assert entries(cache_dir) == []


# ---------------------------------------------------------------- corruption

def _flip(data: bytearray, at: int) -> None:
    data[at] ^= 0x40


def _corrupt(entry: str, how: str) -> None:
    data = bytearray(open(entry, "rb").read())
    if how == "truncated":
        data = data[: len(data) // 2]
    elif how == "one byte short":
        data = data[:-1]
    elif how == "longer":
        data += b"\0" * 64
    elif how == "payload byte flipped":
        _flip(data, len(data) - 1000)
    elif how == "header byte flipped":
        _flip(data, 40)
    elif how == "garbage":
        data = bytearray(np.random.default_rng(7).integers(0, 256, len(data), dtype=np.uint8).tobytes())
    elif how == "empty":
        data = bytearray()
    elif how == "other format version":
        struct.pack_into("<I", data, 8, container.FORMAT_VERSION + 1)
    with open(entry, "wb") as handle:
        handle.write(data)


CORRUPTIONS = ["truncated", "one byte short", "longer", "payload byte flipped", "header byte flipped",
               "garbage", "empty", "other format version"]


@pytest.mark.parametrize("how", CORRUPTIONS)
def test_a_corrupt_entry_is_ignored_and_rebuilt(cache_dir, imports, how):
    original = load_model(BVH)
    (entry,) = entries(cache_dir)
    _corrupt(os.path.join(cache_dir, entry), how)
    reloaded = load_model(BVH)
    assert len(imports) == 2, "a bad entry was used"
    assert_same_load(original, reloaded)
    assert entries(cache_dir) == [entry]
    assert_same_load(original, load_model(BVH))
    assert len(imports) == 2, "the entry was not rebuilt"


def test_an_entry_of_another_loader_version_is_ignored(cache_dir, imports, monkeypatch):
    original = load_model(BVH)
    key = fingerprint.file_key(BVH)
    entry = model_cache.entry_path(str(cache_dir), key)
    with monkeypatch.context() as patch:
        patch.setattr(fingerprint, "LOADER_VERSION", fingerprint.LOADER_VERSION + 1)
        cache_entry.write_entry(entry, key, original, os.path.dirname(BVH))   # same name, other version
    assert_same_load(original, load_model(BVH))
    assert len(imports) == 2
    load_model(BVH)
    assert len(imports) == 2


def test_an_entry_of_another_key_is_ignored(cache_dir, imports, tmp_path):
    other = tmp_path / "other.bvh"
    other.write_text(open(BVH).read() + "\n")           # other content, other key
    load_model(str(other))
    key = fingerprint.file_key(BVH)
    (entry,) = entries(cache_dir)
    os.replace(os.path.join(cache_dir, entry), model_cache.entry_path(str(cache_dir), key))
    model = load_model(BVH)
    assert len(imports) == 2 and model.skeleton.count == 38


# ---------------------------------------------------------------- the folder

def test_an_unwritable_cache_folder_only_turns_caching_off(tmp_path, monkeypatch, imports):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("VIEWER_CACHE_DIR", str(blocker / "models"))       # cannot be created
    first = load_model(BVH)
    second = load_model(BVH)
    assert len(imports) == 2
    assert_same_load(first, second)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_cache_folder_only_turns_caching_off(tmp_path, monkeypatch, imports):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    monkeypatch.setenv("VIEWER_CACHE_DIR", str(folder / "models"))
    try:
        assert load_model(BVH).skeleton.count == 38
        assert load_model(BVH).skeleton.count == 38
    finally:
        folder.chmod(0o755)
    assert len(imports) == 2


def test_a_failed_write_leaves_nothing(cache_dir, monkeypatch, imports):
    def failing(fd, pieces):
        os.write(fd, bytes(pieces[0])[:10])
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as patch:
        patch.setattr(os, "writev", failing)
        assert load_model(BVH).skeleton.count == 38
    assert len(imports) == 1 and os.listdir(cache_dir) == []


def test_no_cache_switch_and_folder_choice():
    assert model_cache.cache_folder({"VIEWER_NO_CACHE": "1", "VIEWER_CACHE_DIR": "/x"}) is None
    assert model_cache.cache_folder({"VIEWER_NO_CACHE": "0", "VIEWER_CACHE_DIR": "/x"}) == "/x"
    assert model_cache.cache_folder({"XDG_CACHE_HOME": "/c"}) == "/c/skelview/models"
    home = os.path.expanduser("~")
    assert model_cache.cache_folder({"XDG_CACHE_HOME": "relative"}) == f"{home}/.cache/skelview/models"
    assert model_cache.cache_folder({}) == f"{home}/.cache/skelview/models"


def test_no_cache_means_every_open_imports(cache_dir, monkeypatch, imports):
    monkeypatch.setenv("VIEWER_NO_CACHE", "1")
    load_model(BVH)
    load_model(BVH)
    assert len(imports) == 2 and entries(cache_dir) == []


def test_eviction_keeps_the_newest_under_the_cap(tmp_path):
    for k, size in enumerate((300, 300, 300, 300)):
        path = tmp_path / f"{k}.model"
        path.write_bytes(b"x" * size)
        os.utime(path, ns=(k * 10 ** 9, k * 10 ** 9))          # 0.model oldest
    stale = tmp_path / ".tmp-123-abc"
    stale.write_bytes(b"half")
    os.utime(stale, (0, 0))
    fresh = tmp_path / ".tmp-456-def"
    fresh.write_bytes(b"being written")
    keep = str(tmp_path / "0.model")
    assert model_cache.evict(str(tmp_path), 700, keep=keep) == 3
    assert sorted(os.listdir(tmp_path)) == [".tmp-456-def", "0.model", "3.model"]


def test_a_hit_marks_the_entry_recently_used(cache_dir):
    load_model(BVH)
    (entry,) = entries(cache_dir)
    path = os.path.join(cache_dir, entry)
    os.utime(path, (1, 1))
    load_model(BVH)
    assert os.path.getmtime(path) > 1e9


# ---------------------------------------------------------------- textures

def _textured_copy(models, folder, with_texture=True):
    source = os.path.join(models, "glTF2", "BoxTextured-glTF")
    os.makedirs(folder)
    for name in os.listdir(source):
        if with_texture or not name.endswith(".png"):
            shutil.copy(os.path.join(source, name), folder)
    return os.path.join(folder, "BoxTextured.gltf")


def test_textures_follow_the_copy_or_rebuild_when_gone(models, cache_dir, imports, tmp_path):
    """A texture beside the model is looked for beside the copy being opened
    first, then where it was; if it is in neither place the entry is rebuilt."""
    a = _textured_copy(models, tmp_path / "a")
    assert load_model(a).materials[0].texture == str(tmp_path / "a" / "CesiumLogoFlat.png")
    b = _textured_copy(models, tmp_path / "b")
    assert load_model(b).materials[0].texture == str(tmp_path / "b" / "CesiumLogoFlat.png")
    c = _textured_copy(models, tmp_path / "c", with_texture=False)
    assert load_model(c).materials[0].texture == str(tmp_path / "a" / "CesiumLogoFlat.png")
    assert len(imports) == 1
    os.unlink(tmp_path / "a" / "CesiumLogoFlat.png")
    assert load_model(c).materials[0].texture is None          # the texture it named is gone: re-imported
    assert len(imports) == 2


# ---------------------------------------------------------------- the benchmark

def test_the_reopen_benchmark_runs_and_prints_its_verdict(capsys):
    from game.bench import reopen as bench_reopen
    assert bench_reopen.main([BVH, "--runs", "1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("command: python -m game.bench reopen ")
    for figure in ("assimp bare import (aiImport*)", "cache off", "first open (cache empty)",
                   "second open (cache warm)", "assimp's import:"):
        assert figure in out


def test_switching_libassimp_changes_the_key(monkeypatch):
    """An entry made with one libassimp is never served for another."""
    keys = {}
    for choice in ("wheel", "system", "/no/such/libassimp.so"):
        monkeypatch.setenv("VIEWER_ASSIMP", choice)
        keys[choice] = fingerprint.file_key(BVH)
    assert len(set(keys.values())) == 3
    monkeypatch.setenv("VIEWER_ASSIMP", "wheel")
    assert fingerprint.file_key(BVH) == keys["wheel"]


def test_a_model_cached_with_one_library_is_imported_again_with_the_other(cache_dir, imports,
                                                                          monkeypatch):
    from assimp_choice import using
    with using("wheel"):
        load_model(BVH)
        load_model(BVH)
    with using("system"):
        load_model(BVH)
        load_model(BVH)
    assert len(imports) == 2
