"""Survive any input: a bounded, seeded sample of the corpus through ``main.py FILE --info``.

The full corpus (every file of assimp-testmodels plus seeded mutants of the
animated ones) is run by ``python scripts/run_corpus.py``; this test runs 40
files of it with the same generator (scripts/make_corpus.py) and the same
harness (scripts/run_corpus.py): invalid/ files (the out-of-memory one
always), other originals, and mutants of every kind written into tmp_path.
Each run must end loaded or as one clean error line naming the file: no
signal, no traceback, no timeout.

``CORPUS_TIMEOUT`` (seconds per file, default 15) and ``CORPUS_JOBS``
(default 2) tune it.
"""
import importlib.util
import os
import random
import sys

import pytest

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
