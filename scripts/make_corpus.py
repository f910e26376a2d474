#!/usr/bin/env python3
"""Build the "survive any input" corpus: real test models plus seeded mutants.

    python scripts/make_corpus.py [--out DIR] [--seed N] [--mutants K] [--models DIR]

The corpus is

* every file of the package assimp-testmodels (its folder found as
  tests/model_files.py finds it: ``$VIEWER_TEST_MODELS``, the folder dpkg
  says the package installed, ``<prefix>/share/assimp/models``; or ``--models``),
  including ``invalid/`` and the non-model files (.txt, .png, .bin, ...) that
  live there.  These are referenced in place, never copied;
* for each animated model of :data:`ANIMATED`, ``K`` truncated mutants (cut at
  seeded byte offsets; the first ones very short), ``K`` byte-flipped mutants
  (a seeded number of bytes replaced by random values, half of them aimed at
  the first KiB where headers and counts live) and, for text formats,
  ``max(1, K // 2)`` mutants whose numbers are replaced with hostile values
  (1e308, nan, -0, 4294967295, ...) and as many with extra tokens inserted.

Each mutant is written to ``DIR/mutants/<origin-slug>/<kind>-<NN>/<basename>``:
it keeps the original's file name (HL1 MDL finds its texture and sequence
files by name) and its companion files (glTF buffers and images, the
``manT.mdl`` / ``man01.mdl`` of an HL1 model, OBJ material libraries) are
copied beside it so that it refers to them as the original does.

``DIR/manifest.jsonl`` lists the whole corpus, one JSON object a line:
``path`` (absolute), ``origin`` (path of the original under the models
folder), ``kind`` (original, truncate, byteflip, numbers, tokens), ``seed``
(the mutant's own seed, derived from the corpus seed, the origin, the kind
and the index; null for originals) and, for mutants, ``detail`` and
``sha256``.  The same ``--seed`` and ``--mutants`` always give the same bytes.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import re
import shutil
import sys
from dataclasses import dataclass
from urllib.parse import unquote

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TESTS = os.path.join(ROOT, "tests")
if TESTS not in sys.path:
    sys.path.insert(0, TESTS)
import model_files  # noqa: E402  (tests/model_files.py: where the test models are)

DEFAULT_OUT = os.path.join(ROOT, "out", "corpus")
DEFAULT_SEED = 0
DEFAULT_MUTANTS = 5
MANIFEST = "manifest.jsonl"
MUTANTS_SUBDIR = "mutants"

# Animated models of assimp-testmodels (paths under its folder): the twelve
# named by the issue, then a few more that `assimp info` reports animations for,
# to exercise other importers' animation code (3DS, an HL1 MDL without
# companions, a glTF with a separate .bin buffer).
ANIMATED = (
    "BVH/01_01.bvh",
    "BVH/Boxing_Toes.bvh",
    "FBX/animation_with_skeleton.fbx",
    "FBX/huesitos.fbx",
    "X/BCN_Epileptic.X",
    "X/anim_test.x",
    "glTF2/simple_skin/simple_skin.gltf",
    "Collada/box_nested_animation.dae",
    "CSM/ThomasFechten.csm",
    "SMD/WusonSMD.smd",
    "MDL/MDL (HL1)/man.mdl",
    "ASE/MotionCaptureROM.ase",
    "3DS/RotatingCube.3DS",
    "Collada/anims_with_full_rotations_between_keys.DAE",
    "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",   # with a .bin buffer
    "MDL/MDL (HL1)/sequence_transitions.mdl",
    "X/Testwuson.X",
)

MUTATION_KINDS = ("truncate", "byteflip")
TEXT_KINDS = ("numbers", "tokens")
KINDS = MUTATION_KINDS + TEXT_KINDS

# What a hostile number becomes: huge, tiny, not finite, negative zero, and the
# integer values that overflow or wrap counts and indices.
HOSTILE_NUMBERS = (
    "1e308", "-1e308", "1e309", "1e-320", "nan", "NaN", "inf", "-inf", "-0", "-0.0",
    "4294967295", "4294967296", "2147483647", "2147483648", "-2147483649", "-1",
    "18446744073709551615", "99999999999999999999999999", "0", "1e38", "3.4e39",
)
# Tokens inserted into text files: brackets and separators of the formats
# (JSON, XML, X, ASE, BVH, SMD, CSM), keywords that open blocks, and quotes.
EXTRA_TOKENS = (
    "{", "}", "[", "]", "(", ")", "<", ">", "</", "/>", ",", ";", ":", "\"", "'",
    "*", "#", "\n", "\x00", "end", "nodes", "JOINT", "End Site", "ROOT", "MOTION",
    "Frames:", "triangles", "skeleton", "time", "*NODE_TM", "Frame {", "<node>",
    "\"nodes\":", "null", "true", "-", ".", "e", "\\", "\xff\xfe",
)
_NUMBER = re.compile(rb"(?<![\w.+\-])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![\w.])")
_TOKEN_GAP = re.compile(rb"\s")
HEADER_BYTES = 1024


@dataclass(frozen=True)
class Spec:
    """One mutant to write: what it is made of and where it goes (relative to the corpus folder)."""

    origin: str          # path under the models folder
    kind: str            # truncate | byteflip | numbers | tokens
    index: int
    seed: int            # the mutant's own seed

    @property
    def relpath(self) -> str:
        return os.path.join(MUTANTS_SUBDIR, slug(self.origin), f"{self.kind}-{self.index:02d}",
                            os.path.basename(self.origin))


def slug(origin: str) -> str:
    """A folder name for an origin path: ``MDL/MDL (HL1)/man.mdl`` -> ``MDL_MDL_HL1_man.mdl``."""
    return re.sub(r"[^A-Za-z0-9.]+", "_", origin).strip("_")


def derived_seed(seed: int, origin: str, kind: str, index: int) -> int:
    """A 63-bit seed of its own for every mutant (independent of the order of generation)."""
    digest = hashlib.sha256(f"{seed}\0{origin}\0{kind}\0{index}".encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def is_text(data: bytes) -> bool:
    """Text formats: no NUL and nearly all printable ASCII in the first 64 KiB."""
    head = data[:65536]
    if not head or b"\0" in head:
        return False
    printable = sum(1 for b in head if 32 <= b < 127 or b in (9, 10, 13))
    return printable >= 0.97 * len(head)


# -- the corpus --------------------------------------------------------------

def find_models_dir(models_dir: str | None = None) -> str:
    """``models_dir`` when given, else the test models' folder found by tests/model_files.py;
    FileNotFoundError (saying how to get it) when that is no folder."""
    if models_dir is None:
        found = model_files.models_dir()
        if found is None:
            raise FileNotFoundError(model_files.missing_reason())
        return found
    if not os.path.isdir(models_dir):
        raise FileNotFoundError(f"{models_dir}: no such folder (the test models are the package "
                                f"{model_files.PACKAGE}: see --models)")
    return models_dir


def original_files(models_dir: str | None = None) -> list[str]:
    """Every file under the models folder, as sorted paths relative to it."""
    models_dir = find_models_dir(models_dir)
    found = []
    for top, dirs, files in os.walk(models_dir):
        dirs.sort()
        for name in files:
            found.append(os.path.relpath(os.path.join(top, name), models_dir))
    return sorted(found)


def plan(seed: int = DEFAULT_SEED, mutants: int = DEFAULT_MUTANTS,
         models_dir: str | None = None, animated=ANIMATED) -> list[Spec]:
    """The mutants of the corpus, in a fixed order, without writing anything."""
    models_dir = find_models_dir(models_dir)
    specs = []
    for origin in animated:
        path = os.path.join(models_dir, origin)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"{path}: animated model missing from the models folder")
        with open(path, "rb") as f:
            text = is_text(f.read(65536))
        kinds = [(kind, mutants) for kind in MUTATION_KINDS]
        if text and mutants > 0:
            kinds += [(kind, max(1, mutants // 2)) for kind in TEXT_KINDS]
        for kind, count in kinds:
            for index in range(count):
                specs.append(Spec(origin, kind, index, derived_seed(seed, origin, kind, index)))
    return specs


def original_entries(models_dir: str | None = None) -> list[dict]:
    models_dir = find_models_dir(models_dir)
    return [{"path": os.path.join(models_dir, rel), "origin": rel, "kind": "original", "seed": None}
            for rel in original_files(models_dir)]


# -- mutations ---------------------------------------------------------------

def _truncate(data: bytes, index: int, rng: random.Random) -> tuple[bytes, str]:
    """A prefix of ``data``: index 0 cuts within the first 64 bytes (magic numbers, headers),
    index 1 within the first KiB, later indices anywhere."""
    size = len(data)
    if index == 0 or size <= 64:
        cut = rng.randint(1, min(64, max(1, size - 1)))
    elif index == 1 or size <= HEADER_BYTES:
        cut = rng.randint(65, min(HEADER_BYTES, size - 1)) if size > 65 else rng.randint(1, size - 1)
    else:
        cut = rng.randint(1, size - 1)
    return data[:cut], f"cut at byte {cut} of {size}"


def _byteflip(data: bytes, index: int, rng: random.Random) -> tuple[bytes, str]:
    """1 .. 128 bytes (log-uniform) replaced by different values, half of them in the header."""
    size = len(data)
    buf = bytearray(data)
    count = min(size, int(2 ** rng.uniform(0, 7)))          # 1 .. 128, log-uniform
    positions = set()
    for _ in range(count):
        if size > HEADER_BYTES and rng.random() < 0.5:
            positions.add(rng.randrange(HEADER_BYTES))
        else:
            positions.add(rng.randrange(size))
    for pos in sorted(positions):
        buf[pos] = (buf[pos] + rng.randint(1, 255)) % 256     # always a different value
    return bytes(buf), f"{len(positions)} bytes replaced"


def _numbers(data: bytes, index: int, rng: random.Random) -> tuple[bytes, str]:
    """Numbers in the text replaced by hostile ones, half of them among the first 200."""
    matches = list(_NUMBER.finditer(data))
    if not matches:
        return data + b" 1e308", "no numbers; appended 1e308"
    count = min(len(matches), rng.choice((1, 2, 3, 5, 10, 30, 100)))
    head = min(len(matches), 200)          # the first numbers: versions, counts, sizes
    chosen = set()
    for _ in range(count):
        chosen.add(rng.randrange(head) if rng.random() < 0.5 else rng.randrange(len(matches)))
    out, last = [], 0
    for i in sorted(chosen):
        m = matches[i]
        out += [data[last:m.start()], rng.choice(HOSTILE_NUMBERS).encode()]
        last = m.end()
    out.append(data[last:])
    return b"".join(out), f"{len(chosen)} numbers replaced"


def _tokens(data: bytes, index: int, rng: random.Random) -> tuple[bytes, str]:
    """1 .. 8 extra tokens inserted at whitespace, preferably near the start."""
    gaps = [m.start() for m in _TOKEN_GAP.finditer(data[:HEADER_BYTES * 16])]
    gaps_all = None
    count = rng.randint(1, 8)
    inserts = []
    for _ in range(count):
        if gaps and rng.random() < 0.6:
            pos = rng.choice(gaps)
        else:
            if gaps_all is None:
                gaps_all = [m.start() for m in _TOKEN_GAP.finditer(data)] or [len(data)]
            pos = rng.choice(gaps_all)
        token = rng.choice(EXTRA_TOKENS).encode("latin-1") * rng.choice((1, 1, 1, 2, 16))
        inserts.append((pos, b" " + token + b" "))
    inserts.sort(key=lambda item: item[0])
    out, last = [], 0
    for pos, token in inserts:
        out += [data[last:pos], token]
        last = pos
    out.append(data[last:])
    return b"".join(out), f"{len(inserts)} tokens inserted"


_MUTATIONS = {"truncate": _truncate, "byteflip": _byteflip, "numbers": _numbers, "tokens": _tokens}


def mutate(data: bytes, kind: str, index: int, seed: int) -> tuple[bytes, str]:
    """The mutant's bytes and a short description of what was done."""
    rng = random.Random(seed)
    step = _MUTATIONS.get(kind)
    if step is None:
        raise ValueError(f"unknown mutation kind {kind!r}")
    return step(data, index, rng)


# -- companion files ---------------------------------------------------------

def companions(origin: str, models_dir: str | None = None) -> list[str]:
    """Files the original refers to (relative to its folder) that a mutant needs beside it."""
    path = os.path.join(find_models_dir(models_dir), origin)
    folder = os.path.dirname(path)
    stem, ext = os.path.splitext(os.path.basename(path))
    found: list[str] = []
    ext = ext.lower()
    if ext == ".gltf":
        try:
            with open(path, encoding="utf-8") as f:
                doc = json.load(f)
        except (OSError, ValueError):
            doc = {}
        for group in ("buffers", "images"):
            for item in doc.get(group, []) or []:
                uri = item.get("uri") if isinstance(item, dict) else None
                if uri and not uri.startswith("data:"):
                    found.append(uri)
    elif ext == ".mdl":
        # Half-Life 1: textures in <stem>T.mdl, sequence groups in <stem>NN.mdl
        pattern = re.compile(re.escape(stem) + r"(T|\d\d)\.mdl$", re.IGNORECASE)
        found += sorted(name for name in os.listdir(folder) if pattern.match(name))
    elif ext == ".obj":
        with open(path, "rb") as f:
            for line in f:
                if line.startswith(b"mtllib"):
                    found += [n.decode("utf-8", "replace") for n in line.split()[1:]]
    result = []
    for rel in found:
        rel = unquote(rel)
        if os.path.isabs(rel) or ".." in rel.replace("\\", "/").split("/"):
            continue
        if os.path.isfile(os.path.join(folder, rel)) and rel not in result:
            result.append(rel)
    return result


# -- writing -----------------------------------------------------------------

def write_mutant(spec: Spec, out: str, models_dir: str | None = None) -> dict:
    """Write one mutant (and copies of its companions) under ``out``; its manifest entry."""
    models_dir = find_models_dir(models_dir)
    source = os.path.join(models_dir, spec.origin)
    with open(source, "rb") as f:
        data = f.read()
    mutant, detail = mutate(data, spec.kind, spec.index, spec.seed)
    target = os.path.join(out, spec.relpath)
    folder = os.path.dirname(target)
    os.makedirs(folder, exist_ok=True)
    copied = []
    for rel in companions(spec.origin, models_dir):
        dest = os.path.join(folder, rel)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        shutil.copyfile(os.path.join(os.path.dirname(source), rel), dest)
        copied.append(rel)
    with open(target, "wb") as f:
        f.write(mutant)
    entry = {"path": os.path.abspath(target), "origin": spec.origin, "kind": spec.kind,
             "seed": spec.seed, "index": spec.index, "detail": detail,
             "sha256": hashlib.sha256(mutant).hexdigest()}
    if copied:
        entry["companions"] = copied
    return entry


def clear_mutants(out: str) -> None:
    """Remove mutants of an earlier run (only the ``mutants/`` folder this script writes)."""
    folder = os.path.join(out, MUTANTS_SUBDIR)
    if os.path.isdir(folder) and os.path.isfile(os.path.join(out, MANIFEST)):
        shutil.rmtree(folder)


def write_manifest(entries: list[dict], path: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        for entry in entries:
            f.write(json.dumps(entry, sort_keys=True) + "\n")


def read_manifest(path: str) -> list[dict]:
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


def make_corpus(out: str = DEFAULT_OUT, seed: int = DEFAULT_SEED, mutants: int = DEFAULT_MUTANTS,
                models_dir: str | None = None) -> tuple[list[dict], str]:
    """Write the mutants and the manifest; return (entries, manifest path).
    ``models_dir`` None: the test models' folder found by tests/model_files.py."""
    models_dir = find_models_dir(models_dir)
    os.makedirs(out, exist_ok=True)
    clear_mutants(out)
    entries = original_entries(models_dir)
    entries += [write_mutant(spec, out, models_dir) for spec in plan(seed, mutants, models_dir)]
    manifest = os.path.join(out, MANIFEST)
    write_manifest(entries, manifest)
    return entries, manifest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="make_corpus.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=DEFAULT_OUT, help=f"corpus folder (default {DEFAULT_OUT})")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"corpus seed (default {DEFAULT_SEED})")
    parser.add_argument("--mutants", type=int, default=DEFAULT_MUTANTS, metavar="K",
                        help=f"mutants of each kind per animated model (default {DEFAULT_MUTANTS})")
    parser.add_argument("--models", default=None, metavar="DIR",
                        help=f"test models folder (default: ${model_files.ENV}, else the folder of the "
                             f"installed package {model_files.PACKAGE}, else <prefix>/share/assimp/models)")
    args = parser.parse_args(argv)
    if args.mutants < 0:
        parser.error("--mutants must be >= 0")
    try:
        entries, manifest = make_corpus(args.out, args.seed, args.mutants, args.models)
    except FileNotFoundError as exc:
        print(f"make_corpus.py: error: {exc}", file=sys.stderr)
        return 1
    counts: dict[str, int] = {}
    for entry in entries:
        counts[entry["kind"]] = counts.get(entry["kind"], 0) + 1
    summary = ", ".join(f"{kind} {n}" for kind, n in counts.items())
    print(f"{len(entries)} files ({summary}); manifest {manifest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
