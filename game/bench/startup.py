"""``python -m game.bench startup [FILE]``: how soon the real window is up
and animating, with numba's cache empty (the first run after a clone) and
warm (every later run), beside the old start measured in the same run.

Each run starts ``main.py FILE`` (the window, under the virtual display of
``DISPLAY``, or an Xvfb started here when it is unset) with
``VIEWER_STARTUP_TRACE=1`` (game/app/startup_trace.py) and reads its
stderr: seconds from the launch to "window shown" and "first animated
frame", to "kernels ready" (the compiled kernels switched on), and the
longest frame interval up to 1 s after the switch.  ``VIEWER_KERNELS``:
``background`` (now: numpy at once, kernels compiled in a child process)
and ``wait`` (the old start: the model is shown once the kernels are
ready).  "Empty" runs get a fresh ``NUMBA_CACHE_DIR`` and model cache
(``VIEWER_CACHE_DIR``), never the user's; "warm" runs reuse them.
"""
from __future__ import annotations

import os
import queue
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from game.bench.files import ROOT

MAIN = os.path.join(ROOT, "main.py")
PREFIX = "startup-trace:"
TARGET_SECONDS = 1.0      # window up after the set-up; first animated frame after the window
MODES = ("background", "wait")


def start_display() -> tuple[str, subprocess.Popen | None]:
    """``DISPLAY`` when set; else an Xvfb on the first free display from :90
    (its process returned for :func:`stop_display`); RuntimeError when none starts."""
    if os.environ.get("DISPLAY"):
        return os.environ["DISPLAY"], None
    if shutil.which("Xvfb") is None:
        raise RuntimeError("startup: DISPLAY is unset and Xvfb is not installed (apt-get install xvfb)")
    for number in range(90, 100):
        if os.path.exists(f"/tmp/.X11-unix/X{number}") or os.path.exists(f"/tmp/.X{number}-lock"):
            continue
        server = subprocess.Popen(["Xvfb", f":{number}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(100):                     # up to 10 s for its socket
            if os.path.exists(f"/tmp/.X11-unix/X{number}"):
                return f":{number}", server
            if server.poll() is not None:
                break
            time.sleep(0.1)
        server.kill()
    raise RuntimeError("startup: could not start Xvfb on :90 ... :99")


def stop_display(server: subprocess.Popen | None) -> None:
    if server is not None:
        server.terminate()
        server.wait(timeout=10)


def _reader(stream, lines: queue.Queue) -> None:
    for line in stream:
        lines.put((time.time(), line))
    lines.put((time.time(), None))


def parse(line: str) -> dict[str, float]:
    """A trace line -> {event: unix seconds}, or for the frame intervals
    {"longest frame interval": ms, "median frame interval": ms}; {} for any other line."""
    if not line.startswith(PREFIX):
        return {}
    words = line[len(PREFIX):].split()
    if words[:3] == ["longest", "frame", "interval"]:
        return {"longest frame interval": float(words[3]), "median frame interval": float(words[5])}
    return {" ".join(words[:-1]): float(words[-1])}


def run_once(path: str, mode: str, env: dict, timeout: float) -> dict:
    """One window start: seconds from the launch to each trace event, and
    the longest frame interval (ms); the window is ended after that figure."""
    launch = time.time()
    child = subprocess.Popen([sys.executable, MAIN, path], cwd=ROOT, env=dict(env, VIEWER_KERNELS=mode),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_reader, args=(child.stderr, lines), daemon=True).start()
    found, other = {}, []
    try:
        while "longest frame interval" not in found:
            _, line = lines.get(timeout=max(0.1, launch + timeout - time.time()))
            if line is None:
                raise RuntimeError(f"startup: main.py ended early ({mode}): {' '.join(other[-3:])}")
            events = parse(line)
            if not events:
                other.append(line.strip())
            for name, value in events.items():
                found[name] = value if name.endswith("frame interval") else value - launch
    except queue.Empty:
        raise RuntimeError(f"startup: no complete trace within {timeout:g} s ({mode}); got {found}") from None
    finally:
        child.terminate()
        child.wait(timeout=30)
    return found


def measure(path: str, runs: int, timeout: float, env: dict) -> list[dict]:
    """Rows (mode, cache, figures): per mode one run on empty caches, then
    the median of ``runs`` on the caches it filled."""
    rows = []
    folders = {mode: tempfile.mkdtemp(prefix=f"bench-startup-{mode}-") for mode in MODES}
    try:
        for cache in ("empty", "warm"):
            for mode in MODES:
                folder = folders[mode]
                run_env = dict(env, NUMBA_CACHE_DIR=os.path.join(folder, "numba"),
                               VIEWER_CACHE_DIR=os.path.join(folder, "models"), VIEWER_STARTUP_TRACE="1")
                samples = [run_once(path, mode, run_env, timeout) for _ in range(1 if cache == "empty" else runs)]
                rows.append({"mode": mode, "cache": cache, "runs": len(samples),
                             **{k: statistics.median(s[k] for s in samples) for k in samples[0]}})
    finally:
        for folder in folders.values():
            shutil.rmtree(folder, ignore_errors=True)
    return rows


def setup_seconds() -> float:
    """Seconds of ``scripts/setup.sh`` with everything in place (./run.sh runs it first)."""
    start = time.perf_counter()
    subprocess.run([os.path.join(ROOT, "scripts", "setup.sh")], check=True, capture_output=True)
    return time.perf_counter() - start


def _line(row: dict) -> str:
    window, first = row["window shown"], row["first animated frame"]
    return (f"{row['mode']:<11} {row['cache']:<6} {row['runs']:>4} | {window:>8.2f} {first:>9.2f} "
            f"{first - window:>9.2f} | {row['kernels ready']:>9.2f} {row['longest frame interval']:>9.0f} "
            f"{row['median frame interval']:>6.0f}")


def print_startup(command: str, path: str, runs: int, timeout: float) -> int:
    """Measure and print the table and the targets; 0 when both are met now."""
    display, server = start_display()
    try:
        setup = setup_seconds()
        rows = measure(path, runs, timeout, dict(os.environ, DISPLAY=display))
    finally:
        stop_display(server)
    print(f"command: {command}")
    print(f"file: {os.path.basename(path)}; display {display}; scripts/setup.sh with all in place "
          f"{setup:.2f} s; seconds from launching main.py (median of {runs} warm runs)")
    print(f"{'kernels':<11} {'cache':<6} {'runs':>4} | {'window':>8} {'animated':>9} {'after win':>9} | "
          f"{'compiled':>9} {'frame ms: max':>9} {'median':>6}")
    for row in rows:
        print(_line(row))
    met = True
    for row in (r for r in rows if r["mode"] == "background"):
        window, after = row["window shown"], row["first animated frame"] - row["window shown"]
        ok = window <= TARGET_SECONDS and after <= TARGET_SECONDS
        met &= ok
        print(f"target (cache {row['cache']}): window within {TARGET_SECONDS:g} s ({window:.2f}), first animated "
              f"frame within {TARGET_SECONDS:g} s after it ({after:.2f}): {'met' if ok else 'NOT met'}")
    return 0 if met else 1
