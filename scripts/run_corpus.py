#!/usr/bin/env python3
"""Run ``main.py FILE --info`` over the corpus, once per libassimp, and classify every run.

    python scripts/run_corpus.py [--corpus-manifest FILE | --generate [--out DIR] [--mutants K]]
                                 [--assimp LIST] [--timeout S] [--jobs N] [--sample N] [--seed N]
                                 [--report OUT.jsonl]

Without ``--corpus-manifest`` the corpus is generated first (as
``--generate``: scripts/make_corpus.py into ``--out`` with ``--seed`` and
``--mutants``).  ``--assimp`` is a comma-separated list of libassimp choices
(the values of ``VIEWER_ASSIMP``: ``wheel``, ``system`` or a library's path;
default: each of ``wheel``, ``system`` present on this machine).  Each file is
run once per choice, with ``VIEWER_ASSIMP`` set to it and the model cache off
(``VIEWER_NO_CACHE=1``) so that every run really imports, in its own
subprocess (its own session, so that on timeout the whole process group,
workers included, is killed) and is

* ``loaded``       exit 0 and no traceback on stderr;
* ``clean error``  exit 1 and exactly one line on stderr that names the file
                   (its path or basename) and is not a traceback;
* ``crash``        killed by a signal (negative return code or 128+N), any
                   traceback, an exit 1 whose stderr is not that one named
                   line, or any other exit status;
* ``hang``         still running after ``--timeout`` seconds (or a child it
                   left behind kept its output open that long).

Prints the command, each library as it describes itself once opened, the
tally with one column per library, the files one library loads and another
does not (the first 20 of each direction, with the other library's last
stderr line), then for each library its crashes and hangs with their last
stderr line, the clean errors that are ``internal error`` (a Python
exception the CLI caught: worth a look), the loads that wrote to stderr and
the slowest runs; then the elapsed time.  Exit status 1 when any library had
a crash or hang, 2 for bad arguments or a missing test-models folder, else 0.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import shlex
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
MAIN = os.path.join(ROOT, "main.py")
for _folder in (HERE, ROOT):                   # make_corpus; the game package (locate)
    if _folder not in sys.path:
        sys.path.insert(0, _folder)
import make_corpus  # noqa: E402

from game.core.errors import ModelError  # noqa: E402
from game.io.assimp import locate as assimp_locate  # noqa: E402

DEFAULT_TIMEOUT = 20.0
DEFAULT_JOBS = 2
LOADED, CLEAN, CRASH, HANG = "loaded", "clean error", "crash", "hang"
CATEGORIES = (LOADED, CLEAN, CRASH, HANG)
STDERR_KEEP = 4000          # characters of stderr kept per run (the end of it)
CHOICES = ("wheel", "system")   # the libraries --assimp defaults to, those present
ASSIMP_ENV = assimp_locate.ENV  # VIEWER_ASSIMP
NO_CACHE_ENV = "VIEWER_NO_CACHE"
DIFFERENCES_SHOWN = 20      # files listed per direction of "one loads, the other does not"
DESCRIBE_TIMEOUT = 60.0     # seconds for a library to be opened and describe itself


@dataclass
class Result:
    path: str
    category: str
    reason: str
    returncode: int | None
    elapsed: float
    stderr: str = ""
    origin: str = ""
    kind: str = ""
    traceback: bool = False
    internal_error: bool = False
    extra: dict = field(default_factory=dict)
    library: str = ""           # the VIEWER_ASSIMP choice of the run ("" when not set by us)

    @property
    def last_stderr_line(self) -> str:
        lines = stderr_lines(self.stderr)
        return lines[-1] if lines else ""


def stderr_lines(stderr: str) -> list[str]:
    """The non-blank lines of stderr, split at newlines only (not at the control
    characters str.splitlines also splits at, which a message quoting bytes of
    a broken file may contain)."""
    return [line for line in stderr.replace("\r\n", "\n").split("\n") if line.strip()]


def command(path: str, python: str | None = None, main: str | None = None) -> list[str]:
    """The command run for one corpus file."""
    return [python or sys.executable, main or MAIN, path, "--info"]


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


def classify(path: str, returncode: int | None, stderr: str, timed_out: bool = False,
             leaked: bool = False) -> tuple[str, str]:
    """(category, reason) for one finished (or timed-out) run of ``main.py path --info``."""
    has_traceback = "Traceback (most recent call last)" in stderr or "\nTraceback" in stderr \
        or stderr.startswith("Traceback")
    if timed_out:
        if leaked:
            return HANG, f"main.py exited {returncode} but a child process kept running"
        return HANG, "timed out"
    if returncode is None:
        return HANG, "no exit status"
    if returncode < 0:
        return CRASH, f"killed by {_signal_name(-returncode)}"
    if returncode >= 128:
        return CRASH, f"exit {returncode} (killed by {_signal_name(returncode - 128)}?)"
    if has_traceback:
        return CRASH, f"traceback (exit {returncode})"
    lines = stderr_lines(stderr)
    if returncode == 0:
        return LOADED, "exit 0" + (f", {len(lines)} stderr lines" if lines else "")
    if returncode == 1:
        if len(lines) != 1:
            return CRASH, f"exit 1 with {len(lines)} stderr lines (want exactly one)"
        names = {path, os.path.basename(path)} - {""}
        if not any(name in lines[0] for name in names):
            return CRASH, "exit 1 but the stderr line does not name the file"
        return CLEAN, "exit 1, one line naming the file"
    return CRASH, f"exit {returncode}"


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def run_one(path: str, timeout: float = DEFAULT_TIMEOUT, python: str | None = None,
            env: dict | None = None, entry: dict | None = None, main: str | None = None) -> Result:
    """Run ``main.py path --info`` in its own session and classify it."""
    main = main or MAIN
    child_env = dict(os.environ if env is None else env)
    child_env.pop("VIEWER_TRACEBACK", None)        # measure what the user sees
    start = time.monotonic()
    proc = subprocess.Popen(command(path, python, main), cwd=os.path.dirname(os.path.abspath(main)),
                            env=child_env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    timed_out = leaked = False
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        timed_out = True
        leaked = proc.poll() is not None           # main.py is gone; a child holds stderr open
        _kill_group(proc)
        try:
            _, err = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:      # something outside the group holds stderr
            proc.kill()
            proc.stderr.close()
            proc.wait()
            err = b""
    finally:
        _kill_group(proc)                          # no worker outlives its run
    elapsed = time.monotonic() - start
    stderr = err.decode("utf-8", "replace")
    category, reason = classify(path, proc.returncode, stderr, timed_out, leaked)
    entry = entry or {}
    return Result(path=path, category=category, reason=reason, returncode=proc.returncode,
                  elapsed=elapsed, stderr=stderr[-STDERR_KEEP:],
                  origin=entry.get("origin", ""), kind=entry.get("kind", ""),
                  traceback="Traceback" in stderr, internal_error="internal error" in stderr)


def run_many(entries: list[dict], timeout: float = DEFAULT_TIMEOUT, jobs: int = DEFAULT_JOBS,
             python: str | None = None, progress=None, main: str | None = None,
             env: dict | None = None) -> list[Result]:
    """Run every manifest entry (dicts with at least ``path``), ``jobs`` at a time, in order;
    ``env`` (default: this process's) is the children's environment."""
    def one(entry):
        result = run_one(entry["path"], timeout, python, env=env, entry=entry, main=main)
        if progress:
            progress(result)
        return result
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        return list(pool.map(one, entries))


# -- the libraries ------------------------------------------------------------

def default_choices() -> list[str]:
    """Each of :data:`CHOICES` present on this machine, in that order."""
    return [choice for choice in CHOICES if assimp_locate.present(choice)]


def parse_choices(text: str | None) -> list[str]:
    """The libraries of ``--assimp`` (``None``: :func:`default_choices`): the
    comma-separated, stripped, de-duplicated choices, in order.  ValueError
    (one line) when the list is empty, or names a library that is not here."""
    if text is None:
        choices = default_choices()
        if not choices:
            raise ValueError(f"no libassimp on this machine (tried {', '.join(CHOICES)}): "
                             f"pip install {assimp_locate.WHEEL_PIN} or install "
                             f"{assimp_locate.SYSTEM_PACKAGE}")
        return choices
    choices = []
    for choice in (part.strip() for part in text.split(",")):
        if choice and choice not in choices:
            choices.append(choice)
    if not choices:
        raise ValueError(f"--assimp {text!r}: no library named (e.g. --assimp {','.join(CHOICES)})")
    for choice in choices:
        try:
            assimp_locate.locate(choice)
        except ModelError as exc:
            raise ValueError(f"--assimp {choice}: {exc}") from None
    return choices


def library_env(choice: str, base: dict | None = None) -> dict:
    """The environment of a run with ``choice``: ``base`` (default: this process's)
    with ``VIEWER_ASSIMP=choice`` and the model cache off."""
    return {**(os.environ if base is None else base), ASSIMP_ENV: choice, NO_CACHE_ENV: "1"}


def describe_library(choice: str, python: str | None = None, main: str | None = None,
                     timeout: float = DESCRIBE_TIMEOUT) -> str:
    """How the library of ``choice`` describes itself once opened (with the
    version it reports), by the ``game`` beside ``main`` in ``python``; when it
    cannot be opened, where it was found and the last line of the error."""
    code = "from game.io.assimp.library import library; print(library().describe())"
    folder = os.path.dirname(os.path.abspath(main or MAIN))
    try:
        done = subprocess.run([python or sys.executable, "-c", code], cwd=folder,
                              env=library_env(choice), stdin=subprocess.DEVNULL,
                              capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.SubprocessError) as exc:
        problem = str(exc)
    else:
        out = [line for line in done.stdout.splitlines() if line.strip()]
        if done.returncode == 0 and out:
            return out[-1]
        lines = stderr_lines(done.stderr)
        problem = lines[-1] if lines else f"exit {done.returncode}"
    try:
        where = assimp_locate.locate(choice).describe()
    except ModelError as exc:
        where = str(exc)
    return f"{where} -- cannot be opened: {problem}"


def run_libraries(entries: list[dict], choices: list[str], timeout: float = DEFAULT_TIMEOUT,
                  jobs: int = DEFAULT_JOBS, python: str | None = None, progress=None,
                  main: str | None = None) -> dict[str, list[Result]]:
    """Run every entry once per choice (``VIEWER_ASSIMP`` set to it, the model
    cache off), ``jobs`` runs at a time, file by file; {choice: results in
    entry order}, each result's ``library`` its choice."""
    envs = {choice: library_env(choice) for choice in choices}

    def one(pair):
        entry, choice = pair
        result = run_one(entry["path"], timeout, python, env=envs[choice], entry=entry, main=main)
        result.library = choice
        if progress:
            progress(result)
        return result
    pairs = [(entry, choice) for entry in entries for choice in choices]
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        results = list(pool.map(one, pairs))
    return {choice: results[i::len(choices)] for i, choice in enumerate(choices)}


def differences(by_choice: dict[str, list[Result]]) -> dict[tuple[str, str], list[tuple[Result, Result]]]:
    """For each ordered pair of libraries (a, b): the files a loads and b does
    not, as (a's result, b's result), in entry order.  The lists of
    ``by_choice`` are the same entries in the same order."""
    out = {}
    for a in by_choice:
        for b in by_choice:
            if a != b:
                out[(a, b)] = [(ra, rb) for ra, rb in zip(by_choice[a], by_choice[b])
                               if ra.category == LOADED and rb.category != LOADED]
    return out


def tally(results: list[Result]) -> dict[str, int]:
    counts = {category: 0 for category in CATEGORIES}
    for result in results:
        counts[result.category] += 1
    return counts


def sample(entries: list[dict], count: int, seed: int) -> list[dict]:
    """A seeded sample of ``count`` entries, in manifest order."""
    if count >= len(entries):
        return list(entries)
    chosen = set(random.Random(seed).sample(range(len(entries)), count))
    return [entry for i, entry in enumerate(entries) if i in chosen]


def _describe(result: Result) -> str:
    label = result.path
    if result.kind and result.kind != "original":
        label += f"  [{result.kind} of {result.origin}]"
    return label


def report(results: list[Result], elapsed: float, out=None) -> None:
    """The report of one library's run: tally, crashes and hangs, noisy loads,
    internal errors, the slowest runs, the elapsed time; to ``out`` (default:
    the current ``sys.stdout``)."""
    out = out or sys.stdout
    counts = tally(results)
    width = max(len(c) for c in CATEGORIES)
    print(f"\n{len(results)} files:", file=out)
    for category in CATEGORIES:
        print(f"  {category:<{width}}  {counts[category]}", file=out)
    tracebacks = sum(r.traceback for r in results)
    print(f"  ({tracebacks} with a traceback on stderr)", file=out)
    _sections(results, out)
    print(f"\nelapsed: {elapsed:.1f} s", file=out)


def _sections(results: list[Result], out, nothing: bool = False) -> None:
    """Crashes and hangs, noisy loads, internal errors and the slowest runs of one
    library; with ``nothing``, a line saying so when there is none of the first three."""
    shown = False
    for category in (CRASH, HANG):
        bad = [r for r in results if r.category == category]
        if bad:
            shown = True
            print(f"\n{category.upper()} ({len(bad)}):", file=out)
            for r in bad:
                print(f"  {_describe(r)}", file=out)
                lines = stderr_lines(r.stderr)
                if len(lines) > 1:
                    print(f"      first stderr line: {lines[0]}", file=out)
                print(f"      {r.reason}, {r.elapsed:.1f} s; last stderr line: {r.last_stderr_line or '(none)'}",
                      file=out)
    noisy = [r for r in results if r.category == LOADED and r.last_stderr_line]
    if noisy:
        shown = True
        print(f"\nloaded, but wrote to stderr ({len(noisy)}):", file=out)
        for r in noisy:
            print(f"  {_describe(r)}\n      {r.last_stderr_line}", file=out)
    internal = [r for r in results if r.category == CLEAN and r.internal_error]
    if internal:
        shown = True
        print(f"\nclean errors that are internal errors ({len(internal)}):", file=out)
        for r in internal:
            print(f"  {_describe(r)}\n      {r.last_stderr_line}", file=out)
    if nothing and not shown:
        print("\nno crash, no hang, no internal error, no load that wrote to stderr", file=out)
    slowest = sorted(results, key=lambda r: r.elapsed, reverse=True)[:5]
    if slowest:
        print("\nslowest: " + ", ".join(f"{os.path.basename(r.path)} {r.elapsed:.1f} s" for r in slowest),
              file=out)


def report_libraries(by_choice: dict[str, list[Result]], descriptions: dict[str, str],
                     elapsed: float, out=None, shown: int = DIFFERENCES_SHOWN) -> None:
    """The side-by-side report: each library's description, the tally with one
    column per library, the files one loads and another does not (counts, the
    first ``shown`` of each direction with the other's last stderr line), then
    each library's own sections, headed by it; then the elapsed time.  To
    ``out`` (default: the current ``sys.stdout``)."""
    out = out or sys.stdout
    choices = list(by_choice)
    files = len(next(iter(by_choice.values()), []))
    name_width = max(len(c) for c in choices)
    print("\nlibraries:", file=out)
    for choice in choices:
        print(f"  {choice:<{name_width}}  {descriptions.get(choice, '(not described)')}", file=out)

    counts = {choice: tally(results) for choice, results in by_choice.items()}
    tracebacks = {choice: sum(r.traceback for r in results) for choice, results in by_choice.items()}
    label = "(with a traceback)"
    width = max(len(label), *(len(c) for c in CATEGORIES))
    columns = [max(len(choice), 6) for choice in choices]
    print(f"\n{files} files, each run once per library:", file=out)
    print(f"  {'':<{width}}" + "".join(f"  {c:>{w}}" for c, w in zip(choices, columns)), file=out)
    for category in CATEGORIES:
        print(f"  {category:<{width}}" + "".join(f"  {counts[c][category]:>{w}}"
                                                 for c, w in zip(choices, columns)), file=out)
    print(f"  {label:<{width}}" + "".join(f"  {tracebacks[c]:>{w}}" for c, w in zip(choices, columns)),
          file=out)

    for (a, b), pairs in differences(by_choice).items():
        print(f"\nloaded by {a}, not by {b}: {len(pairs)}", file=out)
        for ra, rb in pairs[:shown]:
            print(f"  {_describe(ra)}\n      {b}: {rb.category}: {rb.last_stderr_line or '(no stderr)'}",
                  file=out)
        if len(pairs) > shown:
            print(f"  ... and {len(pairs) - shown} more", file=out)

    for choice in choices:
        description = descriptions.get(choice)
        print(f"\n=== {choice}: {description} ===" if description else f"\n=== {choice} ===", file=out)
        _sections(by_choice[choice], out, nothing=True)
    print(f"\nelapsed: {elapsed:.1f} s", file=out)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="run_corpus.py", description=__doc__.split("\n\n")[0])
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--corpus-manifest", metavar="FILE", help="manifest written by make_corpus.py")
    source.add_argument("--generate", action="store_true",
                        help="generate the corpus first (the default without --corpus-manifest)")
    parser.add_argument("--out", default=make_corpus.DEFAULT_OUT,
                        help=f"folder for --generate (default {make_corpus.DEFAULT_OUT})")
    parser.add_argument("--mutants", type=int, default=make_corpus.DEFAULT_MUTANTS, metavar="K",
                        help=f"mutants of each kind per animated model for --generate "
                             f"(default {make_corpus.DEFAULT_MUTANTS})")
    parser.add_argument("--seed", type=int, default=make_corpus.DEFAULT_SEED,
                        help="seed of the generated corpus and of --sample (default %(default)s)")
    parser.add_argument("--sample", type=int, metavar="N", help="run only a seeded sample of N files")
    parser.add_argument("--assimp", metavar="LIST",
                        help=f"comma-separated libassimp choices to run each file with (values of "
                             f"{ASSIMP_ENV}: {', '.join(CHOICES)} or a library's path; default: each of "
                             f"{', '.join(CHOICES)} present on this machine)")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT, metavar="S",
                        help="wall-clock limit per file in seconds (default %(default)s)")
    parser.add_argument("--jobs", type=int, default=DEFAULT_JOBS, metavar="N",
                        help="files run at once (default %(default)s)")
    parser.add_argument("--python", default=sys.executable, help="interpreter for main.py (default: this one)")
    parser.add_argument("--main", default=MAIN,
                        help="main.py to run, e.g. of another checkout (default %(default)s)")
    parser.add_argument("--report", metavar="OUT.jsonl",
                        help="write every result (with its library) as JSON lines")
    parser.add_argument("-v", "--verbose", action="store_true", help="print every result as it finishes")
    return parser


def _load_entries(args: argparse.Namespace) -> list[dict]:
    """The manifest's entries (generating the corpus unless one was given), sampled if asked.
    FileNotFoundError (one line) when the manifest or the test-models folder is missing."""
    if args.corpus_manifest:
        entries = make_corpus.read_manifest(args.corpus_manifest)
        print(f"corpus: {args.corpus_manifest} ({len(entries)} files)")
    else:
        entries, manifest = make_corpus.make_corpus(args.out, args.seed, args.mutants)
        print(f"corpus: generated {manifest} (seed {args.seed}, {args.mutants} mutants of each kind; "
              f"{len(entries)} files)")
    if args.sample:
        entries = sample(entries, args.sample, args.seed)
        print(f"sample: {len(entries)} files (seed {args.seed})")
    return entries


def _progress_printer(verbose: bool, total: int):
    """A callback for run_many: crashes and hangs (every result if verbose), else every 100th."""
    done = [0]

    def progress(result: Result) -> None:
        done[0] += 1
        if verbose or result.category in (CRASH, HANG):
            library = f" ({result.library})" if result.library else ""
            print(f"[{done[0]}/{total}] {result.category}{library}: {_describe(result)} "
                  f"({result.reason}, {result.elapsed:.1f} s)", flush=True)
        elif done[0] % 100 == 0:
            print(f"[{done[0]}/{total}] ...", flush=True)

    return progress


def _write_report(path: str, results: list[Result]) -> None:
    with open(path, "w", encoding="utf-8") as f:
        for r in results:
            f.write(json.dumps(asdict(r)) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.timeout <= 0 or args.jobs < 1 or (args.sample is not None and args.sample < 1):
        parser.error("--timeout must be > 0, --jobs and --sample >= 1")
    try:
        choices = parse_choices(args.assimp)
    except ValueError as exc:
        parser.error(str(exc))

    started = time.monotonic()
    print("command: " + shlex.join([sys.executable, *sys.argv]) if argv is None
          else "command: run_corpus.py " + shlex.join(argv))
    try:
        entries = _load_entries(args)
    except FileNotFoundError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    descriptions = {choice: describe_library(choice, args.python, args.main) for choice in choices}
    print(f"each file: {ASSIMP_ENV}=CHOICE {NO_CACHE_ENV}=1 "
          f"{shlex.join(command('FILE', args.python, args.main))}  for CHOICE in {', '.join(choices)} "
          f"(timeout {args.timeout:g} s, {args.jobs} jobs)", flush=True)
    progress = _progress_printer(args.verbose, len(entries) * len(choices))
    by_choice = run_libraries(entries, choices, args.timeout, args.jobs, args.python, progress,
                              args.main)
    if args.report:
        _write_report(args.report, [r for results in zip(*by_choice.values()) for r in results])
    report_libraries(by_choice, descriptions, time.monotonic() - started)
    bad = any(counts[CRASH] or counts[HANG] for counts in map(tally, by_choice.values()))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
