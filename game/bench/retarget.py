"""``python -m game.bench retarget [--source BVH] [--target FILE ...] [--runs N]``:
retargeting (:mod:`game.anim.retarget`) timed and measured.

For the source's first clip (default 01_01.bvh) onto each character
(default: the assimp test model X/BCN_Epileptic.X, found as the tests find
it, and the test rig derived from the source, tests/retarget_rigs.py: A-pose,
random bone rolls, arms 0.8, legs 1.2, x100 units, Z-up), it prints:

- where the pairs came from (:func:`game.analysis.bone_map.auto_map` when
  that module exists, else the same names -- for BCN the hand-written map of
  tests/retarget_rigs.py, since same names pair nothing there), how many;
- G (degrees and axis), the leg ratio k;
- seconds to retarget (the least of ``--runs``, everything from the rests'
  alignment to the Clip), the frames (key times) and whether the timing is
  exactly the source's;
- mean / max bone direction error (degrees, over every key time) of the
  bones with one mapped child and of those with several (hips, chest,
  hands: their mean child direction; with the rest mismatch the alignment
  leaves there, :func:`game.analysis.retarget_quality.rest_direction_mismatch`),
  and of the individual child edges;
- the round trip source -> character -> source: mean / max degrees between
  the source's mapped joints' world rotations and the round trip's;
- foot skate (:func:`game.analysis.retarget_quality.foot_skate`) of the
  source and of the result (the feet: the joints paired with LeftFoot /
  RightFoot; leg lengths and ups as the alignment measures them), in model
  units / s and in leg lengths / s;
- how high the result's feet float: their lowest height over the clip above
  the character's rest floor (leg lengths), with ``ground="rest"`` (the
  method's default) and ``ground="clip"``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from game.bench.files import ROOT

SOURCE = os.path.join(ROOT, "assets", "models", "01_01.bvh")
TESTS = os.path.join(ROOT, "tests")
RIG = "rig"                                     # --target value: the derived test rig
BCN = "X/BCN_Epileptic.X"                       # relative to the assimp test models


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m game.bench retarget")
    parser.add_argument("--source", default=SOURCE, help="the motion (its first clip)")
    parser.add_argument("--target", nargs="+", default=[BCN, RIG],
                        help=f"characters: files, paths relative to the assimp test models, or '{RIG}'")
    parser.add_argument("--runs", type=int, default=3, help="timed retargets per character (the least counts)")
    return parser


def _helpers():
    """tests/retarget_rigs.py and tests/model_files.py (the tests folder on sys.path)."""
    if TESTS not in sys.path:
        sys.path.insert(0, TESTS)
    import model_files
    import retarget_rigs
    return retarget_rigs, model_files


def _pairs(target, source, rigs, is_bcn: bool):
    """(pairs, where they came from)."""
    try:
        from game.analysis import bone_map
    except ImportError:
        bone_map = None
    if bone_map is not None:
        mapping = bone_map.auto_map(target, source)
        t_index = {n: j for j, n in enumerate(target.skeleton.names)}
        s_index = {n: j for j, n in enumerate(source.skeleton.names)}
        return [(t_index[t], s_index[s]) for t, s in mapping.pairs.items()], "bone_map.auto_map"
    if is_bcn:
        return rigs.index_pairs(target, source, rigs.BCN_PAIRS), "hand-written (tests/retarget_rigs.py)"
    return rigs.same_name_pairs(target, source), "same names"


def _load_target(spec: str, source, rigs, model_files):
    from game.io.load import load_model
    if spec == RIG:
        names = set(source.skeleton.names)
        if not set(rigs.ARMS) | set(rigs.LEGS) <= names:
            return None, "the derived rig needs a CMU-named source (LeftArm, RightArm, LeftUpLeg, RightUpLeg)"
        return rigs.derived_rig(source), "derived rig (A-pose, rolls, arms 0.8, legs 1.2, x100, Z-up)"
    path = spec
    if not os.path.exists(path):
        folder = model_files.models_dir()
        if folder is None:
            return None, model_files.missing_reason()
        path = os.path.join(folder, spec)
    model = load_model(path)
    model.source = path
    return model, path


def _feet(source, pairs):
    """(source feet, target feet) of the pairs whose source joint is named like a foot."""
    names = source.skeleton.names
    found = [(t, s) for t, s in pairs if names[s] in ("LeftFoot", "RightFoot")]
    if len(found) < 2:
        found = [(t, s) for t, s in pairs if "foot" in names[s].lower() or "ankle" in names[s].lower()]
    return [s for _, s in found], [t for t, _ in found]


def _lowest_above_floor(model, clip, joints, up, times) -> float:
    from game.analysis import retarget_quality as quality
    from game.anim import retarget
    rest = retarget.rest_world(model.skeleton)[0]
    floor = float((rest[joints] @ up).min())
    positions, _ = quality.world_pose(model, clip, times)
    return float((positions[:, joints] @ up).min()) - floor


def measure(source, target, pairs, runs: int) -> dict:
    """The figures of one retarget (see the module docstring)."""
    from game.analysis import retarget_quality as quality
    from game.anim import retarget
    best = float("inf")
    for _ in range(max(runs, 1)):
        start = time.perf_counter()
        clip = retarget.retarget_clip(target, source, 0, pairs)
        best = min(best, time.perf_counter() - start)
    al = retarget.align_rigs(target, source, pairs, 0)
    result = retarget.with_clip(target, clip)
    index = len(target.clips)
    times = retarget.key_times(source.clips[0])
    directions = quality.bone_direction_errors(result, index, source, 0, pairs, times, al)
    edges = quality.edge_direction_errors(result, index, source, 0, pairs, times, al)
    back_pairs = [(s, t) for t, s in pairs]
    back = retarget.with_clip(source, retarget.retarget_clip(source, result, index, back_pairs))
    mapped = np.unique([s for _, s in pairs])
    trip = quality.rotation_round_trip_error(source, 0, back, len(source.clips), joints=mapped, seconds=times)
    s_feet, t_feet = _feet(source, pairs)
    row = {"seconds": best, "frames": len(retarget.key_times(clip)),
           "timing": quality.frame_alignment(source.clips[0], clip), "alignment": al,
           "mismatch": quality.rest_direction_mismatch(al), "directions": directions, "edges": edges,
           "trip": trip}
    if s_feet:
        row["skate_source"] = quality.foot_skate_details(source, 0, s_feet, times, al.source_up, al.source_leg)
        row["skate_result"] = quality.foot_skate_details(result, index, t_feet, times, al.target_up, al.target_leg)
        grounded = retarget.with_clip(target, retarget.retarget_clip(target, source, 0, pairs, ground="clip"))
        row["float_rest"] = _lowest_above_floor(result, index, t_feet, al.target_up, times) / al.target_leg
        row["float_clip"] = _lowest_above_floor(grounded, index, t_feet, al.target_up, times) / al.target_leg
    return row


def _rotation_text(q) -> str:
    angle = float(np.degrees(2.0 * np.arccos(min(abs(q[0]), 1.0))))
    axis = q[1:] * np.sign(q[0] or 1.0)
    norm = float(np.linalg.norm(axis))
    return "identity" if angle < 1e-9 else f"{angle:.2f} deg about ({', '.join(f'{v:.3f}' for v in axis / norm)})"


def print_row(name: str, source, target, pairs, origin: str, row: dict) -> None:
    al = row["alignment"]
    timing = row["timing"]
    print(f"\n{os.path.basename(source.source)} -> {name}")
    print(f"  pairs           {len(pairs)} ({origin}); root {target.skeleton.names[al.target_joints[al.root]]}"
          f" <- {source.skeleton.names[al.source_joints[al.root]]}")
    print(f"  G               {_rotation_text(al.rotation)}; up source {al.source_up.round(3).tolist()}, "
          f"target {al.target_up.round(3).tolist()}")
    print(f"  leg ratio k     {al.scale:.6g} (target leg {al.target_leg:.4g}, source leg {al.source_leg:.4g} units)")
    print(f"  retarget        {row['seconds'] * 1000:.1f} ms (least of runs), {row['frames']} frames, "
          f"timing {'exact' if timing.exact else 'NOT exact'} (max key time difference "
          f"{timing.max_time_difference:.3g} s, duration difference {timing.duration_difference:.3g} s)")
    d, e = row["directions"], row["edges"]
    for label, columns in (("one child", al.follows), ("several", al.has_direction & ~al.follows)):
        if columns.any():
            part = d[:, columns]
            print(f"  bone direction  {label:<10}mean {np.nanmean(part):.3g} deg, max {np.nanmax(part):.3g} deg "
                  f"({int(columns.sum())} bones; rest mismatch after the alignment: max "
                  f"{np.nanmax(row['mismatch'][columns]):.3g} deg)")
    print(f"  child edges     mean {np.nanmean(e):.3g} deg, max {np.nanmax(e):.3g} deg "
          f"({int((~np.isnan(e[0])).sum())} edges)")
    print(f"  round trip      mean {row['trip'].mean():.3g} deg, max {row['trip'].max():.3g} deg "
          f"(world rotations of the {row['trip'].shape[1]} mapped source joints)")
    if "skate_source" in row:
        for label, skate in (("source", row["skate_source"]), ("result", row["skate_result"])):
            print(f"  skate {label:<10}{skate.mean:.4g} units/s = {skate.mean / skate.leg:.4g} leg/s "
                  f"(leg {skate.leg:.4g}, contact band {skate.threshold:.3g}, "
                  f"{int(skate.contacts.sum())} contact intervals)")
        print(f"  feet float      ground='rest' {row['float_rest']:+.3f} leg, "
              f"ground='clip' {row['float_clip']:+.3f} leg (lowest foot over the clip above the rest floor)")


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    print("command: python -m game.bench retarget " + " ".join(argv))
    from game.io.load import load_model
    rigs, model_files = _helpers()
    source = load_model(args.source)
    source.source = args.source
    if not source.clips:
        print(f"{args.source} has no clip to retarget")
        return 1
    try:
        from game.analysis import bone_map  # noqa: F401
        print("pairs: game.analysis.bone_map.auto_map")
    except ImportError:
        print("pairs: game.analysis.bone_map is missing: same names (BCN: the hand-written map)")
    status = 0
    for spec in args.target:
        target, label = _load_target(spec, source, rigs, model_files)
        if target is None:
            print(f"\n{spec}: skipped ({label})")
            continue
        pairs, origin = _pairs(target, source, rigs, "BCN_Epileptic" in spec)
        if not pairs:
            print(f"\n{spec}: no pairs ({origin})")
            status = 1
            continue
        name = os.path.basename(label) if spec != RIG else label
        print_row(name, source, target, pairs, origin, measure(source, target, pairs, args.runs))
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
