"""Survive any input: a bounded, seeded sample of the corpus through ``main.py FILE --info``.

The full corpus (every file of assimp-testmodels plus seeded mutants of the
animated ones) is run by ``python scripts/run_corpus.py``; this test runs 40
files of it with the same generator (scripts/make_corpus.py) and the same
harness (scripts/run_corpus.py): invalid/ files (the out-of-memory one
always), other originals, and mutants of every kind written into tmp_path.
Each run must end loaded or as one clean error line naming the file: no
signal, no traceback, no timeout.

The script's report of both libraries side by side (``--assimp``: each file
once with the wheel's libassimp, once with the system's) is checked on
made-up results and on three real files (the system half skipped where that
library is absent), as are the option's parsing and the one error line when
the test models are missing.

``CORPUS_TIMEOUT`` (seconds per file, default 15) and ``CORPUS_JOBS``
(default 2) tune it.
"""
import importlib.util
import io
import json
import os
import random
import subprocess
import sys

import pytest

from game.io.assimp import locate

import assimp_choice

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _load(name):
    """Import scripts/<name>.py (run_corpus imports make_corpus under that name)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, os.path.join(ROOT, "scripts", f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


make_corpus = _load("make_corpus")
run_corpus = _load("run_corpus")

SEED = 20240611                              # of the sample
CORPUS_SEED = make_corpus.DEFAULT_SEED       # the full corpus of scripts/run_corpus.py: the sampled
MUTANTS = make_corpus.DEFAULT_MUTANTS        # mutants are the same bytes (only they are written)
TIMEOUT = float(os.environ.get("CORPUS_TIMEOUT", "15"))
JOBS = int(os.environ.get("CORPUS_JOBS", "2"))
ALWAYS = ("invalid/OutOfMemory.off",)        # the memory bomb of the package
N_INVALID = 6                                # invalid/ files, ALWAYS included
N_PER_KIND = 4                               # mutants of each kind
N_TOTAL = 40


def corpus_sample(models_dir, out):
    """The 40 entries, fixed by SEED; the sampled mutants are written under ``out``."""
    rng = random.Random(SEED)
    originals = make_corpus.original_entries(models_dir)
    invalid = [e for e in originals if e["origin"].startswith("invalid/")]
    others = [e for e in originals if not e["origin"].startswith("invalid/")]
    chosen_invalid = [e for e in invalid if e["origin"] in ALWAYS]
    chosen_invalid += rng.sample([e for e in invalid if e["origin"] not in ALWAYS],
                                 N_INVALID - len(chosen_invalid))
    specs = make_corpus.plan(CORPUS_SEED, MUTANTS, models_dir)
    mutants = []
    for kind in make_corpus.KINDS:
        of_kind = [s for s in specs if s.kind == kind]
        mutants += [make_corpus.write_mutant(s, out, models_dir)
                    for s in rng.sample(of_kind, min(N_PER_KIND, len(of_kind)))]
    rest = rng.sample(others, N_TOTAL - len(chosen_invalid) - len(mutants))
    return chosen_invalid + mutants + rest


def test_sample_is_deterministic(models, tmp_path):
    first = corpus_sample(models, str(tmp_path / "a"))
    second = corpus_sample(models, str(tmp_path / "b"))
    assert len(first) == N_TOTAL
    assert [(e["origin"], e["kind"], e.get("sha256")) for e in first] == \
           [(e["origin"], e["kind"], e.get("sha256")) for e in second]
    kinds = {e["kind"] for e in first}
    assert kinds == {"original", *make_corpus.KINDS}
    assert sum(e["origin"].startswith("invalid/") for e in first) == N_INVALID


def test_mutant_keeps_its_companions(models, tmp_path):
    spec = next(s for s in make_corpus.plan(SEED, 1, models)
                if s.origin.endswith("AnimatedMorphCube.gltf") and s.kind == "byteflip")
    entry = make_corpus.write_mutant(spec, str(tmp_path), models)
    assert os.path.basename(entry["path"]) == "AnimatedMorphCube.gltf"
    assert os.path.isfile(os.path.join(os.path.dirname(entry["path"]), "AnimatedMorphCube.bin"))
    man = next(s for s in make_corpus.plan(SEED, 1, models) if s.origin.endswith("/man.mdl"))
    entry = make_corpus.write_mutant(man, str(tmp_path), models)
    assert sorted(entry["companions"]) == ["man01.mdl", "manT.mdl"]


@pytest.mark.parametrize("stderr,code,timed_out,category", [
    ("", 0, False, "loaded"),
    ("main.py: error: /x/a.bvh: is empty\n", 1, False, "clean error"),
    ("main.py: error: a.bvh: is empty\n", 1, False, "clean error"),
    ("main.py: error: /x/a.bvh: found \"0.0\x1e\"\n", 1, False, "clean error"),
    ("main.py: error: something else\n", 1, False, "crash"),
    ("ai_assert failure\nmain.py: error: /x/a.bvh: bad\n", 1, False, "crash"),
    ("Traceback (most recent call last):\n  File ...\nValueError: /x/a.bvh\n", 1, False, "crash"),
    ("Traceback (most recent call last):\n", 0, False, "crash"),
    ("", -11, False, "crash"),
    ("", 134, False, "crash"),
    ("", 2, False, "crash"),
    ("", None, True, "hang"),
])
def test_classification(stderr, code, timed_out, category):
    assert run_corpus.classify("/x/a.bvh", code, stderr, timed_out)[0] == category


def test_corpus_sample_survives(models, tmp_path):
    entries = corpus_sample(models, str(tmp_path))
    results = run_corpus.run_many(entries, timeout=TIMEOUT, jobs=JOBS)
    counts = run_corpus.tally(results)
    bad = [r for r in results if r.category in (run_corpus.CRASH, run_corpus.HANG) or r.traceback]
    lines = [f"{r.category}: {r.path} [{r.kind} of {r.origin}] ({r.reason}, {r.elapsed:.1f} s): "
             f"{r.last_stderr_line or '(no stderr)'}" for r in bad]
    summary = ", ".join(f"{k} {v}" for k, v in counts.items())
    assert not bad, f"{len(bad)} of {len(results)} runs did not survive ({summary}):\n" + "\n".join(lines)
    assert counts[run_corpus.LOADED] + counts[run_corpus.CLEAN] == N_TOTAL


def test_the_viewer_survives_dropping_the_sample(models, tmp_path):
    """The same sample dropped on one offscreen viewer: every file either
    replaces the model or shows its error while the model keeps playing."""
    drop_corpus = _load("drop_corpus")
    entries = corpus_sample(models, str(tmp_path))
    outcome = drop_corpus.drop_all([e["path"] for e in entries], log=lambda *a: None)
    assert outcome["broken"] == []
    assert len(outcome["replaced"]) + len(outcome["error shown"]) == N_TOTAL
    assert outcome["error shown"] and outcome["replaced"]


# -- both libraries side by side (scripts/run_corpus.py --assimp) ---------------

# loaded by both, refused by both, and (6.0.5 loads it, 5.2.4 refuses it) one that may differ
TINY = ("BVH/01_01.bvh", "invalid/empty.obj", "glTF2/simple_skin/simple_skin.gltf",
        "glTF2/wrongTypes/badObject.gltf")


def _result(path, library, category, stderr="", elapsed=0.5):
    return run_corpus.Result(path=path, category=category, reason=category, returncode=0,
                             elapsed=elapsed, stderr=stderr, origin=os.path.basename(path),
                             kind="original", traceback="Traceback" in stderr, library=library)


def test_assimp_option_parses_a_list():
    assimp_choice.require("wheel")
    assert run_corpus.build_parser().parse_args([]).assimp is None
    assert run_corpus.parse_choices(" wheel , wheel,,") == ["wheel"]
    path = locate.locate("wheel").path
    assert run_corpus.parse_choices(f"{path},wheel") == [path, "wheel"]
    assert run_corpus.parse_choices(None) == [c for c in ("wheel", "system") if locate.present(c)]
    assert run_corpus.default_choices() == run_corpus.parse_choices(None)


def test_assimp_option_with_both_libraries():
    assimp_choice.require("wheel")
    assimp_choice.require("system")
    assert run_corpus.parse_choices("system,wheel") == ["system", "wheel"]
    assert run_corpus.parse_choices(None) == ["wheel", "system"]


@pytest.mark.parametrize("value,message", [
    (" , ", "no library named"),
    ("/no/such/libassimp.so.5", "/no/such/libassimp.so.5: no such file"),
    ("/no/such/libassimp.so.5, wheel", "--assimp /no/such/libassimp.so.5: "),
])
def test_assimp_option_refuses(value, message, capsys):
    with pytest.raises(ValueError, match=message):
        run_corpus.parse_choices(value)
    with pytest.raises(SystemExit) as exit_:
        run_corpus.main(["--assimp", value, "--corpus-manifest", "/no/such/manifest.jsonl"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "run_corpus.py: error: " in err and message in err and "Traceback" not in err


def test_library_env_sets_the_choice_and_turns_the_cache_off():
    env = run_corpus.library_env("system", {"PATH": "/bin", "VIEWER_NO_CACHE": "0"})
    assert env == {"PATH": "/bin", "VIEWER_ASSIMP": "system", "VIEWER_NO_CACHE": "1"}
    assert run_corpus.library_env("wheel")["PATH"] == os.environ["PATH"]


def test_side_by_side_report_lists_what_one_loads_and_the_other_not():
    paths = [f"/c/{name}.bvh" for name in ("both", "a1", "a2", "a3", "b1", "none")]
    a = [_result(paths[0], "A", "loaded"), _result(paths[1], "A", "loaded"),
         _result(paths[2], "A", "loaded"), _result(paths[3], "A", "loaded", elapsed=3.0),
         _result(paths[4], "A", "crash", "Traceback (most recent call last):\nValueError: boom\n"),
         _result(paths[5], "A", "clean error", f"main.py: error: {paths[5]}: bad\n")]
    b = [_result(paths[0], "B", "loaded"),
         _result(paths[1], "B", "clean error", f"main.py: error: {paths[1]}: no joints\n"),
         _result(paths[2], "B", "hang"), _result(paths[3], "B", "clean error", "x\n"),
         _result(paths[4], "B", "loaded"),
         _result(paths[5], "B", "clean error", f"main.py: error: {paths[5]}: bad\n")]
    by_choice = {"A": a, "B": b}
    diff = run_corpus.differences(by_choice)
    assert [ra.path for ra, _ in diff[("A", "B")]] == paths[1:4]
    assert [(ra.path, rb.category) for ra, rb in diff[("B", "A")]] == [(paths[4], "crash")]

    out = io.StringIO()
    run_corpus.report_libraries(by_choice, {"A": "libassimp 1.0 (a)", "B": "libassimp 2.0 (b)"},
                                12.0, out=out, shown=2)
    text = out.getvalue()
    lines = text.splitlines()
    assert "  A  libassimp 1.0 (a)" in lines and "  B  libassimp 2.0 (b)" in lines
    table = lines[lines.index("6 files, each run once per library:") + 1:][:6]
    assert table[0].split() == ["A", "B"]
    assert [row.rsplit(None, 2)[0].strip() for row in table[1:]] == \
           ["loaded", "clean error", "crash", "hang", "(with a traceback)"]
    assert [row.split()[-2:] for row in table[1:]] == \
           [["4", "2"], ["1", "3"], ["1", "0"], ["0", "1"], ["1", "0"]]
    start = lines.index("loaded by A, not by B: 3")
    assert lines[start + 1:start + 6] == [
        f"  {paths[1]}", f"      B: clean error: main.py: error: {paths[1]}: no joints",
        f"  {paths[2]}", "      B: hang: (no stderr)", "  ... and 1 more"]
    start = lines.index("loaded by B, not by A: 1")
    assert lines[start + 1:start + 3] == [f"  {paths[4]}", "      A: crash: ValueError: boom"]
    a_section = text.index("=== A: libassimp 1.0 (a) ===")
    b_section = text.index("=== B: libassimp 2.0 (b) ===")
    assert a_section < text.index("CRASH (1):") < b_section < text.index("HANG (1):")
    assert text.index("slowest: a3.bvh 3.0 s") < b_section
    assert lines[-1] == "elapsed: 12.0 s"


@pytest.fixture
def tiny_manifest(models, tmp_path):
    entries = [e for e in make_corpus.original_entries(models) if e["origin"] in TINY]
    assert sorted(e["origin"] for e in entries) == sorted(TINY)
    manifest = str(tmp_path / "manifest.jsonl")
    make_corpus.write_manifest(entries, manifest)
    return manifest


@pytest.mark.parametrize("choices", ["wheel", "wheel,system"])
def test_run_corpus_reports_each_library(choices, tiny_manifest, models, tmp_path, capsys):
    """The real script on three real files, once per library: the descriptions,
    one column each, the differences as the results have them, the records."""
    choices = choices.split(",")
    for choice in choices:
        assimp_choice.require(choice)
    records = str(tmp_path / "report.jsonl")
    code = run_corpus.main(["--corpus-manifest", tiny_manifest, "--assimp", ",".join(choices),
                            "--jobs", str(JOBS), "--timeout", str(TIMEOUT), "--report", records])
    text = capsys.readouterr().out
    lines = text.splitlines()
    with open(records, encoding="utf-8") as f:
        results = [json.loads(line) for line in f]
    assert code == 0, text
    assert [r["library"] for r in results] == choices * len(TINY)
    assert sorted({r["origin"] for r in results}) == sorted(TINY)
    assert "VIEWER_ASSIMP=CHOICE VIEWER_NO_CACHE=1" in text
    for choice in choices:
        described = next(line for line in lines if line.startswith(f"  {choice}  "))
        assert described.split()[1] == "libassimp" and locate.locate(choice).path in described
        assert "cannot be opened" not in described
        assert f"=== {choice}: {described.split(None, 1)[1]} ===" in lines
    table = lines[lines.index(f"{len(TINY)} files, each run once per library:") + 1:][:6]
    assert table[0].split() == choices
    by_category = {row.rsplit(None, len(choices))[0].strip(): row.split()[-len(choices):]
                   for row in table[1:]}
    for i, choice in enumerate(choices):
        mine = [r for r in results if r["library"] == choice]
        for category in run_corpus.CATEGORIES:
            assert by_category[category][i] == str(sum(r["category"] == category for r in mine))
    assert all(r["category"] == "clean error" for r in results if r["origin"] == "invalid/empty.obj")
    loaded = {(r["library"], r["origin"]) for r in results if r["category"] == "loaded"}
    for a in choices:
        for b in choices:
            if a != b:
                only_a = [o for o in TINY if (a, o) in loaded and (b, o) not in loaded]
                start = lines.index(f"loaded by {a}, not by {b}: {len(only_a)}")
                listed = lines[start + 1:start + 1 + 2 * len(only_a)]
                assert [line.strip() for line in listed[0::2]] == \
                       [os.path.join(models, o) for o in only_a]
                assert all(line.startswith(f"      {b}: clean error: main.py: error: ")
                           for line in listed[1::2])
    if len(choices) == 1:
        assert not any(line.startswith("loaded by ") for line in lines)


def test_missing_models_folder_is_one_error_line(tmp_path):
    assimp_choice.require("wheel")
    env = {**os.environ, "VIEWER_TEST_MODELS": str(tmp_path / "no-models")}
    done = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "run_corpus.py"),
                           "--assimp", "wheel", "--out", str(tmp_path / "corpus")],
                          env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert lines[0].startswith("run_corpus.py: error: assimp test models not found: ")
    assert str(tmp_path / "no-models") in lines[0]
