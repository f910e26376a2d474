"""Benchmarks: ``python -m game.bench {load,reopen,update,crowd,render,startup,record,reduce,retarget} ...``.

Each prints its command and its figures beside the baselines, measured in
the same run:

load    cold load into ready-to-play data vs libassimp's bare import (game/bench/load.py)
reopen  the model cache's re-open vs the import (game/bench/reopen.py)
update  animation + propagation, 1 and 1000 characters (game/bench/crowd.py)
crowd   N characters; --table for N = 1 ... 10000, --json for one object (game/bench/crowd.py)
render  frame time of a crowd under this machine's OpenGL, offscreen (game/bench/render.py)
startup the real window's start, numba's cache empty and warm, vs the old start (game/bench/startup.py)
record  --record's speed against real time, PNG and MP4, and where a frame's time goes (game/bench/record.py)
reduce  key reduction against every key and uniform decimation at the same error (game/bench/reduce.py)
retarget  01_01.bvh onto BCN_Epileptic.X and a rig unlike it: time, direction and round-trip errors, foot skate (game/bench/retarget.py)
"""
import argparse
import os
import sys

from game.bench import crowd, load, reopen
from game.bench.files import DEFAULT_FILE, ROOT

STARTUP_FILE = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")   # ./run.sh's default


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m game.bench")
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("reopen", add_help=False)          # its own options: game/bench/reopen.py
    sub.add_parser("record", add_help=False)          # its own options: game/bench/record.py
    sub.add_parser("reduce", add_help=False)          # its own options: game/bench/reduce.py
    sub.add_parser("retarget", add_help=False)        # its own options: game/bench/retarget.py
    for name, frames in (("load", None), ("update", 50), ("crowd", 50), ("render", 15)):
        command = sub.add_parser(name)
        command.add_argument("file", nargs="?", default=DEFAULT_FILE)
        if frames is not None:
            command.add_argument("--frames", type=int, default=frames)
    sub.choices["load"].add_argument("--runs", type=int, default=7)
    sub.choices["crowd"].add_argument("--characters", type=int, default=1000)
    sub.choices["crowd"].add_argument("--json", action="store_true")
    sub.choices["crowd"].add_argument("--table", action="store_true",
                                      help="N = 1, 10, 100, 1000, 10000 beside the numpy and naive baselines")
    sub.choices["render"].add_argument("--characters", type=int, nargs="+",
                                       default=[1, 10, 100, 300, 1000, 3000])
    sub.choices["render"].add_argument("--size", default="1280x720")
    startup = sub.add_parser("startup")
    startup.add_argument("file", nargs="?", default=STARTUP_FILE)
    startup.add_argument("--runs", type=int, default=3, help="warm-cache runs per mode (median)")
    startup.add_argument("--timeout", type=float, default=300.0, help="seconds per window start at most")
    return parser


def main(argv: list[str]) -> int:
    if argv[:1] == ["reopen"]:
        return reopen.main(argv[1:])
    if argv[:1] == ["record"]:                        # its own options: game/bench/record.py
        from game.bench import record
        return record.main(argv[1:])
    if argv[:1] == ["reduce"]:                        # its own options: game/bench/reduce.py
        from game.bench import reduce
        return reduce.main(argv[1:])
    if argv[:1] == ["retarget"]:                      # its own options: game/bench/retarget.py
        from game.bench import retarget
        return retarget.main(argv[1:])
    args = build_parser().parse_args(argv)
    command = "python -m game.bench " + " ".join(argv)
    if args.what == "load":
        return load.print_load(command, args.file, args.runs)
    if args.what == "startup":
        from game.bench import startup
        return startup.print_startup(command, args.file, args.runs, args.timeout)
    if args.what == "render":
        from game.bench import render
        width, height = (int(v) for v in args.size.lower().split("x"))
        return render.print_table(command, args.file, args.characters, args.frames, (width, height))
    from game.io.load import load_model
    model = load_model(args.file)
    if args.what == "update":
        return crowd.print_update(command, model, args.file, args.frames)
    if args.table:
        return crowd.print_table(command, model, args.file, args.frames)
    return crowd.print_crowd(command, model, args.characters, args.frames, args.json)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
