#!/usr/bin/env python3
"""Run ``main.py FILE --info`` over the corpus and classify every run.

    python scripts/run_corpus.py [--corpus-manifest FILE | --generate [--out DIR] [--mutants K]]
                                 [--timeout S] [--jobs N] [--sample N] [--seed N] [--report OUT.jsonl]

Without ``--corpus-manifest`` the corpus is generated first (as
``--generate``: scripts/make_corpus.py into ``--out`` with ``--seed`` and
``--mutants``).  Each file is run in its own subprocess (its own session, so
that on timeout the whole process group, workers included, is killed) and is

* ``loaded``       exit 0 and no traceback on stderr;
* ``clean error``  exit 1 and exactly one line on stderr that names the file
                   (its path or basename) and is not a traceback;
* ``crash``        killed by a signal (negative return code or 128+N), any
                   traceback, an exit 1 whose stderr is not that one named
                   line, or any other exit status;
* ``hang``         still running after ``--timeout`` seconds (or a child it
                   left behind kept its output open that long).

Prints the command, the tally, every crash and hang with its last stderr
line, the clean errors that are ``internal error`` (a Python exception the
CLI caught: worth a look) and the elapsed time.  Exit status 1 when there is
any crash or hang, 2 for bad arguments, else 0.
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
sys.path.insert(0, HERE)
import make_corpus  # noqa: E402

DEFAULT_TIMEOUT = 20.0
DEFAULT_JOBS = 2
LOADED, CLEAN, CRASH, HANG = "loaded", "clean error", "crash", "hang"
CATEGORIES = (LOADED, CLEAN, CRASH, HANG)
STDERR_KEEP = 4000          # characters of stderr kept per run (the end of it)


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
             python: str | None = None, progress=None, main: str | None = None) -> list[Result]:
    """Run every manifest entry (dicts with at least ``path``), ``jobs`` at a time, in order."""
    def one(entry):
        result = run_one(entry["path"], timeout, python, entry=entry, main=main)
        if progress:
            progress(result)
        return result
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        return list(pool.map(one, entries))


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


def report(results: list[Result], elapsed: float, out=sys.stdout) -> None:
    counts = tally(results)
    width = max(len(c) for c in CATEGORIES)
    print(f"\n{len(results)} files:", file=out)
    for category in CATEGORIES:
        print(f"  {category:<{width}}  {counts[category]}", file=out)
    tracebacks = sum(r.traceback for r in results)
    print(f"  ({tracebacks} with a traceback on stderr)", file=out)
    for category in (CRASH, HANG):
        bad = [r for r in results if r.category == category]
        if bad:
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
        print(f"\nloaded, but wrote to stderr ({len(noisy)}):", file=out)
        for r in noisy:
            print(f"  {_describe(r)}\n      {r.last_stderr_line}", file=out)
    internal = [r for r in results if r.category == CLEAN and r.internal_error]
    if internal:
        print(f"\nclean errors that are internal errors ({len(internal)}):", file=out)
        for r in internal:
            print(f"  {_describe(r)}\n      {r.last_stderr_line}", file=out)
    slowest = sorted(results, key=lambda r: r.elapsed, reverse=True)[:5]
    if slowest:
        print("\nslowest: " + ", ".join(f"{os.path.basename(r.path)} {r.elapsed:.1f} s" for r in slowest),
              file=out)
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
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT, metavar="S",
                        help="wall-clock limit per file in seconds (default %(default)s)")
    parser.add_argument("--jobs", type=int, default=DEFAULT_JOBS, metavar="N",
                        help="files run at once (default %(default)s)")
    parser.add_argument("--python", default=sys.executable, help="interpreter for main.py (default: this one)")
    parser.add_argument("--main", default=MAIN,
                        help="main.py to run, e.g. of another checkout (default %(default)s)")
    parser.add_argument("--report", metavar="OUT.jsonl", help="write every result as JSON lines")
    parser.add_argument("-v", "--verbose", action="store_true", help="print every result as it finishes")
    return parser


def _load_entries(args: argparse.Namespace) -> list[dict]:
    """The manifest's entries (generating the corpus unless one was given), sampled if asked."""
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
            print(f"[{done[0]}/{total}] {result.category}: {_describe(result)} "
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

    started = time.monotonic()
    print("command: " + shlex.join([sys.executable, *sys.argv]) if argv is None
          else "command: run_corpus.py " + shlex.join(argv))
    entries = _load_entries(args)
    print(f"each file: {shlex.join(command('FILE', args.python, args.main))}  (timeout {args.timeout:g} s, "
          f"{args.jobs} jobs)", flush=True)
    progress = _progress_printer(args.verbose, len(entries))
    results = run_many(entries, args.timeout, args.jobs, args.python, progress, args.main)
    if args.report:
        _write_report(args.report, results)
    report(results, time.monotonic() - started)
    counts = tally(results)
    return 1 if counts[CRASH] or counts[HANG] else 0


if __name__ == "__main__":
    sys.exit(main())
