"""Command line: argument parsing and the non-window modes.

Every failure the user can cause ends as one line on stderr and a non-zero
exit: 2 for bad arguments, 1 for a file or model problem.  Nothing here
imports GL; ``--info`` imports neither GL nor the compiled kernels.

``A --compare B --json`` prints the A/B comparison report of
:mod:`game.analysis.compare` (``--times`` or ``--fps``, ``--align``,
``--clip`` for A, ``--clip-b`` for B).  ``--compare B`` without ``--json``
shows the comparison in the window, ``--screenshot`` and ``--record``
(game/app/compare_session.py; ``--align`` and ``--clip-b`` apply, ``--times``
and ``--fps`` are the report's only); ``main.py A B`` opens A with B known
(the ``compare.toggle`` key shows it).
"""
from __future__ import annotations

import argparse
import math
import os
import sys

from game.anim.crossfade import DEFAULT_SECONDS as CROSSFADE_SECONDS
from game.core.errors import DisplayError, ViewerError

HERE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_MODEL = os.path.join(HERE, "assets", "models", "Boxing_Toes.bvh")
COMPARE_ALIGNS = ("none", "root", "rigid")     # game.analysis.compare.ALIGNS (not imported here: startup)


class UsageError(Exception):
    """Bad command-line arguments (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):               # one line, no usage dump
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="main.py", description="Skeletal animation viewer.")
    parser.add_argument("model", nargs="?", default=DEFAULT_MODEL,
                        help="model file (FBX, glTF, BVH, Collada, X, ... anything assimp reads)")
    parser.add_argument("second", nargs="?", metavar="B",
                        help="a second model to compare with (shown on Ctrl+B in the window)")
    parser.add_argument("--clip", help="clip to play or export, by name or index (default: the first)")
    parser.add_argument("--info", action="store_true",
                        help="print the joint tree, clips, meshes and warnings, then exit")
    parser.add_argument("--export-poses", metavar="OUT.json",
                        help="write world poses at --times as JSON ('-' for stdout), then exit")
    parser.add_argument("--times", help="comma-separated seconds for --export-poses or --compare, "
                                        "e.g. 0,0.5,1.25")
    parser.add_argument("--export", metavar="OUT.glb|OUT.gltf",
                        help="write the model as glTF 2.0 (skeleton, skins, meshes, materials, "
                             "every clip or --clip NAME|INDEX|all), then exit")
    parser.add_argument("--reduce", metavar="TOL",
                        help="with --export (or --info: only report): drop the keys interpolation reproduces, keeping every "
                             "world position within TOL (model units, or a percentage of the "
                             "skeleton size: 0.1%%)")
    parser.add_argument("--vertices", action="store_true",
                        help="with --export-poses: also every mesh's morph weights and its morphed, "
                             "skinned world-space vertices and normals")
    parser.add_argument("--screenshot", metavar="OUT.png",
                        help="render one frame offscreen (no display needed) to a PNG, then exit")
    parser.add_argument("--time", type=float, default=0.0, metavar="T",
                        help="seconds into the clip for --screenshot (default 0)")
    parser.add_argument("--crowd", type=int, default=1, metavar="N",
                        help="N characters of the model on a grid, each at its own phase and speed")
    parser.add_argument("--size", default="1280x720", metavar="WxH",
                        help="image size for --screenshot and --record (default 1280x720)")
    parser.add_argument("--crossfade", type=float, default=CROSSFADE_SECONDS, metavar="SECONDS",
                        help=f"blend time when switching clips (default {CROSSFADE_SECONDS:g}; "
                             "0 cuts; O cycles it)")
    parser.add_argument("--select", metavar="JOINT",
                        help="select this joint (by name) and show its inspector and motion trail")
    parser.add_argument("--inspector", action="store_true",
                        help="show the inspector panel (the selected joint, its morph weights; "
                             "a model without joints: its morph weights)")
    parser.add_argument("--ghosts", action="store_true",
                        help="show the ghosts (onion skin) from the start (Ctrl+G in the window)")
    parser.add_argument("--curves", action="store_true",
                        help="show the curve view from the start (Ctrl+E in the window)")
    parser.add_argument("--compare", metavar="B",
                        help="compare the model with model B (joints matched by name); with --json: "
                             "print the report (matched joints, errors per time and joint), then exit")
    parser.add_argument("--json", action="store_true",
                        help="with --compare: print the comparison report as JSON to stdout")
    parser.add_argument("--fps", type=float, metavar="N",
                        help="with --record: frames per second (default 30); with --compare: "
                             "compare every 1/N s of the shorter clip (default: every frame of the "
                             "model's clip), or give --times")
    parser.add_argument("--record", metavar="OUT",
                        help="render the clip offscreen on a fixed time step to OUT.mp4, OUT.gif or "
                             "a PNG sequence OUT_%%04d.png (--fps, --from, --to, --size), then exit")
    parser.add_argument("--from", dest="start", type=float, metavar="T",
                        help="with --record: first frame's time in seconds (default 0)")
    parser.add_argument("--to", dest="end", type=float, metavar="T",
                        help="with --record: last time in seconds (default: the clip's end)")
    parser.add_argument("--align", choices=COMPARE_ALIGNS,
                        help="with --compare: align B onto the model at each time first: none "
                             "(default), root (translate B's root joint onto the model's) or rigid "
                             "(best rotation and translation of all matched joints)")
    parser.add_argument("--retarget", metavar="MOTION",
                        help="put the clip of MOTION (BVH, FBX, glTF, ...) onto the model as one more "
                             "clip, the one shown (joints mapped automatically, or --bone-map)")
    parser.add_argument("--retarget-clip", metavar="NAME|INDEX",
                        help="with --retarget: the motion's clip (default: its first)")
    parser.add_argument("--bone-map", metavar="MAP.json",
                        help="with --retarget: the joints to map, {\"model joint\": \"motion joint\"} "
                             "(default: automatic, by names, common rigs' names and topology)")
    parser.add_argument("--save-bone-map", metavar="OUT.json",
                        help="with --retarget: write the bone map used as JSON (to edit and give back "
                             "with --bone-map)")
    parser.add_argument("--beside", action="store_true",
                        help="with --compare: show B beside the model instead of over it (Ctrl+O)")
    parser.add_argument("--clip-b", metavar="NAME|INDEX",
                        help="with --compare: B's clip, by name or index (default: its first)")
    return parser


def parse_size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise UsageError(f"--size: '{text}' is not WIDTHxHEIGHT, e.g. 1280x720") from None
    if not (1 <= width <= 8192 and 1 <= height <= 8192):
        raise UsageError(f"--size: {width}x{height} is outside 1x1 .. 8192x8192")
    return width, height


def parse_times(text: str | None) -> list[float]:
    if text is None:
        raise UsageError("--export-poses needs --times, e.g. --times 0,0.5,1.25")
    try:
        times = [float(part) for part in text.split(",")]
    except ValueError:
        raise UsageError(f"--times: '{text}' is not a comma-separated list of seconds") from None
    if not all(math.isfinite(t) for t in times):
        raise UsageError(f"--times: '{text}' contains a value that is not a finite number")
    return times


def run(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if sum(bool(x) for x in (args.info, args.export_poses, args.screenshot, args.record, args.export)) > 1:
        raise UsageError("use only one of --info, --export-poses, --export, --screenshot and --record")
    if args.reduce is not None and not (args.export or args.info):
        raise UsageError("--reduce is only used with --export or --info, e.g. main.py MODEL --export "
                         "out.glb --reduce 0.1%")
    if args.reduce is not None:
        from game.anim.reduce import parse_tolerance
        try:
            parse_tolerance(args.reduce, 1.0)           # its form; a percentage needs the model's size
        except ValueError as exc:
            raise UsageError(f"--reduce: {exc}") from None
    if args.export and (args.compare or args.second):
        raise UsageError("--export writes one model: leave out the second one")
    check_record_args(args)
    check_retarget_args(args)
    compare_times = check_compare_args(args)
    if args.export_poses:
        times = parse_times(args.times)
    elif args.times is not None and not args.compare:
        raise UsageError("--times is only used with --export-poses or --compare")
    if args.vertices and not args.export_poses:
        raise UsageError("--vertices is only used with --export-poses")
    if not 1 <= args.crowd <= 100_000:
        raise UsageError("--crowd must be between 1 and 100000")
    if not math.isfinite(args.time):
        raise UsageError("--time must be a finite number of seconds")
    if not (math.isfinite(args.crossfade) and 0 <= args.crossfade <= 10):
        raise UsageError("--crossfade must be between 0 and 10 seconds")
    from game.io.worker import process as import_worker
    import_worker.prestart()          # its start-up overlaps with ours
    if args.record:
        from game.app import record
        record.record(args.model, args.record, (args.fps if args.fps is not None else record.DEFAULT_FPS), args.start, args.end,
                      parse_size(args.size), args.clip, args.crowd, select=args.select,
                      inspector=args.inspector, progress=record.terminal_progress(),
                      **_view_options(args))
        return 0
    if args.screenshot:
        from game.app import screenshot
        screenshot.screenshot(args.model, args.screenshot, args.time, parse_size(args.size), args.clip,
                              args.crowd, select=args.select, inspector=args.inspector,
                              **_view_options(args))
        return 0
    if not (args.info or args.export_poses or args.json or args.export or args.save_bone_map):
        from game.io.load import check_readable
        check_readable(args.model)
        for other in (args.compare, args.second, args.retarget, args.bone_map):
            if other:
                check_readable(other)
        return _run_window(args.model, args.clip, args.crowd, args.crossfade, args.select,
                           args.inspector, **_view_options(args))
    from game.io.load import load_model
    if args.export:
        from game.io.export.gltf import check_output
        check_output(args.export)                      # before the load: a bad name fails at once
    model = load_model(args.model)
    model.source = args.model
    retargeted = None
    if args.retarget:
        from game.app import retargeting
        retargeted = retargeting.retarget(model, args.retarget, args.bone_map, args.retarget_clip)
        model = retargeted.model
        if args.save_bone_map:
            from game.analysis.bone_map import save_map
            save_map(retargeted.bone_map, args.save_bone_map)
            print(f"wrote the bone map to {args.save_bone_map} ({len(retargeted.bone_map.pairs)} joints)")
    if args.export and str(args.clip).lower() == "all":
        clip = -1
    elif retargeted is not None and args.clip is None:
        clip = retargeted.clip
    else:
        clip = model.find_clip(args.clip)
    if not (args.info or args.export_poses or args.json or args.export):
        return 0                                        # --save-bone-map alone
    if args.json:
        return run_compare(model, clip, args, compare_times)
    if args.export:
        return run_export(model, args)
    if args.export_poses:
        from game.analysis import pose_export
        pose_export.write_json(pose_export.export_poses(model, clip, times, args.vertices), args.export_poses)
        return 0
    from game.analysis.info import describe
    sys.stdout.write(describe(model))
    if retargeted is not None:
        print("\n".join(retargeted.lines()))
    if args.reduce is not None:
        from game.io.export.gltf import reduction_lines
        for line in reduction_lines(model, args.reduce):
            print(line)
    return 0


def check_retarget_args(args) -> None:
    """Check the --retarget options together.  Raises UsageError."""
    if args.retarget:
        if args.compare and args.json:
            raise UsageError("--retarget with --compare --json: compare the exported file instead")
        return
    for given, name in ((args.retarget_clip, "--retarget-clip"), (args.bone_map, "--bone-map"),
                        (args.save_bone_map, "--save-bone-map")):
        if given is not None:
            raise UsageError(f"{name} is only used with --retarget, e.g. main.py CHARACTER --retarget "
                             f"motion.bvh {name} ...")


def _view_options(args) -> dict:
    """What the Viewer shows from the start beyond the selection: ghosts,
    curve view, the comparison (``--compare B``, or B known: ``main.py A B``)."""
    options = {"ghosts": args.ghosts, "curves": args.curves}
    if args.retarget:
        from game.app.retargeting import Request
        options["retarget"] = Request(args.retarget, args.retarget_clip, args.bone_map)
    if args.compare or args.second:
        options.update(compare=args.compare, second=args.second, align=args.align or "none",
                       clip_b=args.clip_b, beside=args.beside)
    return options


def check_record_args(args) -> None:
    """Check the --record options (before anything is loaded).  Raises UsageError."""
    if not args.record:
        for given, name in ((args.start is not None, "--from"), (args.end is not None, "--to")):
            if given:
                raise UsageError(f"{name} is only used with --record, e.g. main.py --record out.mp4 "
                                 "--from 1 --to 3")
        return
    from game.app import record
    try:
        record.check_range((args.fps if args.fps is not None else record.DEFAULT_FPS), args.start, args.end)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def check_compare_args(args) -> list[float] | None:
    """Check the --compare options together; the explicit ``--times`` for
    --compare (None: ``--fps`` or the default).  Raises UsageError."""
    if args.second and (args.info or args.export_poses or args.json or args.compare):
        raise UsageError(f"{args.second}: a second model is only used by the window (or give it as "
                         f"--compare B)")
    if not args.compare:
        later = args.second is not None                    # main.py A B: B's options for the key
        for given, name in ((args.json, "--json"), (args.fps is not None and not args.record, "--fps"),
                            (args.align is not None and not later, "--align"),
                            (args.clip_b is not None and not later, "--clip-b"),
                            (args.beside and not later, "--beside")):
            if given:
                raise UsageError(f"{name} is only used with --compare, e.g. "
                                 f"main.py A.bvh --compare B.bvh --json")
        return None
    if args.info or args.export_poses:
        raise UsageError("--compare is not used with --info or --export-poses")
    if args.json and (args.screenshot or args.record):
        raise UsageError("use only one of --compare --json, --screenshot and --record")
    if not args.json:
        for given, name in ((args.times is not None, "--times"), (args.fps is not None and not args.record, "--fps")):
            if given:
                raise UsageError(f"{name} with --compare is for the report: add --json")
        return None
    if args.times is not None and args.fps is not None:
        raise UsageError("give --times or --fps, not both")
    if args.fps is not None and not (math.isfinite(args.fps) and args.fps > 0):
        raise UsageError(f"--fps must be a positive number of samples per second, not {args.fps:g}")
    return parse_times(args.times) if args.times is not None else None


def run_export(model, args) -> int:
    """``MODEL --export OUT [--clip NAME|INDEX|all] [--reduce TOL]``: write
    the glTF file; print what was written (and each clip's reduction)."""
    from game.io.export.gltf import export_gltf
    result = export_gltf(model, args.export, args.clip, reduce=args.reduce)
    for line in result.report_lines():
        print(line)
    return 0


def run_compare(model, clip: int, args, times: list[float] | None) -> int:
    """``A --compare B --json``: load B, print the report of
    :mod:`game.analysis.compare` as one JSON line on stdout."""
    import json

    from game.analysis import compare
    from game.io.load import load_model
    other = load_model(args.compare)
    other.source = args.compare
    clip_b = other.find_clip(args.clip_b)
    try:
        seconds = compare.comparison_times(model, clip, other, clip_b, times, args.fps)
    except ValueError as exc:
        raise UsageError(f"--fps: {exc}") from None
    report = compare.compare(model, clip, other, clip_b, seconds, args.align or "none")
    print(json.dumps(compare.report_json(report)))
    return 0


def _run_window(model: str, clip, crowd: int = 1, crossfade: float = CROSSFADE_SECONDS,
                select=None, inspector: bool = False, **options) -> int:
    hint = ("run it in a desktop session (or under Xvfb), or render offscreen with "
            "--screenshot OUT.png")
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise DisplayError("window", f"cannot open a window: no display (DISPLAY is not set); {hint}")
    try:
        from game.app import window as app  # importing pyglet.window needs the display
    except Exception as exc:
        raise DisplayError("window", f"cannot open a window ({exc}); {hint}") from exc
    return window_errors(app.run, model, clip, crowd, crossfade, select, inspector, **options)


def window_errors(run, *args, **kwargs) -> int:
    """``run(*args, **kwargs)`` (the window's loop).  An unexpected error escaping it
    is about the window, not the model: its traceback is logged
    (game/app/crash_log.py) and it becomes a ViewerError on "window"."""
    try:
        return run(*args, **kwargs)
    except (ViewerError, KeyboardInterrupt):
        raise
    except Exception as exc:
        if os.environ.get("VIEWER_TRACEBACK"):
            raise
        from game.app import crash_log
        raise ViewerError("window", crash_log.problem("window", exc)) from None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        return run(argv)
    except UsageError as exc:
        print(f"main.py: error: {exc}", file=sys.stderr)
        return 2
    except ViewerError as exc:
        print(f"main.py: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # never a traceback for the user
        if os.environ.get("VIEWER_TRACEBACK"):
            raise
        target = next((a for a in argv if not a.startswith("-")), DEFAULT_MODEL)
        print(f"main.py: error: {target}: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
