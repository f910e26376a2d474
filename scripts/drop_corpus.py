#!/usr/bin/env python3
"""Drop every corpus file on the viewer (offscreen) and check it survives.

    python scripts/drop_corpus.py [--corpus-manifest FILE] [--sample N --seed N]

One viewer (headless pyglet through EGL, the real renderer) starts on the
default model; each corpus file is then dropped on it as a user would drop
it on the window: the viewer loads it in the background, and the frame goes
on.  A file that loads replaces the model; one that fails must show its
error and leave the model playing.  After every file the frame is drawn and
the pose checked for NaN.  Prints the tally (replaced / error shown /
broken) and exits 1 if anything broke (an exception, a frame that could not
be drawn, a NaN pose, or an error not shown).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path[:0] = [ROOT, HERE]

import make_corpus  # noqa: E402
import run_corpus  # noqa: E402


def drop_all(paths: list[str], log=print) -> dict[str, list[str]]:
    """Drop each path on one offscreen viewer; return {outcome: [paths]}."""
    import numpy as np

    from game.app import screenshot
    window = screenshot.offscreen_window(320, 240)
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh"), synchronous=True)
    renderer = RenderSystem(viewer.world.store)
    outcome: dict[str, list[str]] = {"replaced": [], "error shown": [], "broken": []}
    try:
        for k, path in enumerate(paths):
            try:
                viewer.input.dropped.append(path)
                viewer.tick(1 / 60)
                if viewer._future is not None:
                    viewer._future.exception()          # wait for the loading thread
                viewer.tick(1 / 60)
                window.switch_to()
                renderer.draw(320, 240, viewer.hud_text(), viewer.status, viewer.ui)
                group = next(iter(viewer.world.store), None)
                if group is not None and not np.all(np.isfinite(group.world)):
                    raise RuntimeError("NaN in the pose")
                if viewer.status.startswith("error"):
                    outcome["error shown"].append(path)
                elif viewer.path == path:
                    outcome["replaced"].append(path)
                else:
                    raise RuntimeError(f"neither loaded nor an error shown (status {viewer.status!r})")
            except Exception as exc:
                outcome["broken"].append(path)
                log(f"BROKEN {path}: {type(exc).__name__}: {exc}")
            if (k + 1) % 100 == 0:
                log(f"[{k + 1}/{len(paths)}]")
    finally:
        viewer.close()
        window.close()
    return outcome


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="drop_corpus.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--corpus-manifest", metavar="FILE")
    parser.add_argument("--sample", type=int, metavar="N")
    parser.add_argument("--seed", type=int, default=make_corpus.DEFAULT_SEED)
    args = parser.parse_args(argv)
    print("command: python scripts/drop_corpus.py " + " ".join(argv if argv is not None else sys.argv[1:]))
    entries = (make_corpus.read_manifest(args.corpus_manifest) if args.corpus_manifest
               else make_corpus.make_corpus()[0])
    if args.sample:
        entries = run_corpus.sample(entries, args.sample, args.seed)
    start = time.perf_counter()
    outcome = drop_all([e["path"] for e in entries])
    print(f"{len(entries)} files dropped in {time.perf_counter() - start:.1f} s: "
          + ", ".join(f"{name} {len(paths)}" for name, paths in outcome.items()))
    return 1 if outcome["broken"] else 0


if __name__ == "__main__":
    sys.exit(main())
