"""A/B comparison of two animated skeletons (issue 14): which joints match,
and how far apart they are over time.

Typical use: check an export or a key reduction against the original
(A = ``01_01.bvh``, B = the same motion re-exported)::

    main.py A.bvh --compare B.fbx --json [--times T1,T2,...|--fps N] [--align none|root|rigid]

**Matching** (:func:`match_joints`).  Only *visible* joints take part: the
FBX helper nodes (``<name>_$AssimpFbx$_<part>``, ``Skeleton.hidden``) are
folded into the joint they belong to and never matched or reported.  Two
joints match when their :func:`normalise_name` forms are equal; matching is
one-to-one: when several visible joints of one side share a normalised
name, the first in skeleton order takes part and the others are reported
as unmatched (with the reason).  The pairs are in A's skeleton order.

**Times** (:func:`comparison_times`) are seconds of clip time, used for both
clips, within the *common span*: the shorter of the two clips' durations (a
side with no clip, i.e. its rest pose, does not limit it; two rest poses:
0).  Explicit times are clamped to [0, span] as ``--export-poses`` clamps
to a clip (no looping); otherwise every ``1 / fps`` seconds from 0 over
the span.

**Error** (:func:`compare`).  At each time both models are posed by
:func:`game.anim.posing.pose_at` (the characters' kernels), world
positions in each model's own units and axes (the transform above the
skeleton included).  B's matched positions are then aligned onto A's, per
time (see :data:`ALIGNS`), and the error of a matched pair is the distance
``|p_a - p_b|`` in A's units (no unit conversion: a B in centimetres
against an A in metres shows the difference).  The *skeleton size* is the
diagonal of the box around all of A's visible joints at the comparison
times; relative values are errors divided by it (``None`` when the size is
0, e.g. one joint that never moves).

**JSON** (:func:`report_json`), printed by ``--compare B --json``::

    {"a": source of A, "b": source of B (file names),
     "clip_a", "clip_b": clip names (null: the rest pose),
     "align": "none" | "root" | "rigid",
     "align_root": [name_a, name_b] of the alignment root ("root" only, else null),
     "times": [time],                            # seconds, as compared
     "matched": [[name_a, name_b], ...],         # A's skeleton order
     "unmatched_a": [{"name", "reason"}, ...],   # A's visible joints without a partner
     "unmatched_b": [{"name", "reason"}, ...],
     "max_error", "max_error_relative",          # largest error over all (time, joint)
     "max_time", "max_joint",                    # where: the time, A's joint name
     "median_error", "median_error_relative",    # median over all (time, joint) pairs
     "skeleton_size",                            # A's box diagonal, A's units
     "per_time_max": [error],                    # per time, the largest over the joints
     "per_joint_max": {name_a: error}}           # per matched joint, over the times

Errors are in A's units.  The maximum's ties go to the earliest time, then
to the first joint in A's order.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass

import numpy as np

from game.anim import posing
from game.anim.clip_library import ClipLibrary
from game.core import topology
from game.core.errors import ModelError
from game.core.model import Model

ALIGNS = ("none", "root", "rigid")
"""How B is aligned onto A before measuring, at each time separately:

* ``none``: as posed;
* ``root``: B translated so that its *alignment root* coincides with A's:
  the matched pair whose A joint is the shallowest visible one (fewest
  visible ancestors; ties: the first in A's order), usually the hips;
* ``rigid``: the rotation and translation (no scale, reflections excluded)
  that best fits B's matched joints onto A's in the least-squares sense
  (Kabsch, every matched joint weighted equally).  With one matched joint
  it is a translation; with collinear joints the turn about their line is
  arbitrary but moves none of them.
"""

MAX_TIMES = 100_000          # sample times one comparison takes at most
CHUNK = 2048                 # times posed at once (bounds the posing buffers)
GRID_TOLERANCE = 1e-6        # fraction of a step within which the span's end counts as on the grid

# Name prefixes dropped by normalise_name, after the namespace and lower-casing,
# each only when followed by a separator (space, _, -, .), repeatedly.
PREFIXES = (
    re.compile(r"^mixamorig\d*_"),        # Mixamo with ':' made '_' (mixamorig_Hips, mixamorig1_Hips)
    re.compile(r"^bip\d+[\s_.\-]"),       # 3ds Max Biped: "Bip01 L Thigh", "Bip001_Pelvis"
    re.compile(r"^def[\s_.\-]"),          # Blender Rigify deform bones: "DEF-spine.001"
)
END_SITE = re.compile(r"^endsite_", re.IGNORECASE)   # assimp's BVH end sites: EndSite_<joint>
NAMESPACE = re.compile(r"^.*[:|]")       # "mixamorig:Hips", "Character1:Hips", a "|root|hips" path
SEPARATORS = re.compile(r"[\s_.\-]+")


def normalise_name(name: str) -> str:
    """The form under which joint names are compared.

    In order: everything up to the last ``:`` or ``|`` is dropped (a
    namespace such as ``mixamorig:``, ``mixamorig1:``, ``Character1:``, or a
    DAG path); the name is lower-cased; the prefixes ``mixamorig_`` (and
    ``mixamorig<digits>_``), ``bip<digits>`` + separator (``Bip01 ``,
    ``Bip001_``) and ``def`` + separator (``DEF-``) are dropped, repeatedly;
    then every separator (whitespace, ``_``, ``-``, ``.``) is removed, so
    ``Left_Up-Leg``, ``left up leg`` and ``LeftUpLeg`` are one name.  A step
    that would leave nothing is skipped (``"mixamorig:"`` stays
    ``"mixamorig"``); other prefixes (``ORG-``, ``MCH-``) are kept, so that
    Rigify's helper bones do not collide with its deform bones.

    assimp names a BVH end site ``EndSite_<joint>``; such a name reads as
    ``"endsite"`` + the joint's normalised name, so an end site follows its
    joint's renaming (``EndSite_mixamorig:Head`` is ``EndSite_Head``, not
    ``Head``).
    """
    text = str(name)
    end_site = END_SITE.match(text)
    if end_site and len(text) > end_site.end():
        return "endsite" + normalise_name(text[end_site.end():])
    text = _unless_empty(NAMESPACE.sub("", text), text.rstrip(":|"))
    text = text.lower()
    stripped = True
    while stripped:
        stripped = False
        for prefix in PREFIXES:
            shorter = prefix.sub("", text)
            if shorter != text and SEPARATORS.sub("", shorter):
                text, stripped = shorter, True
    return _unless_empty(SEPARATORS.sub("", text), text)


def _unless_empty(text: str, fallback: str) -> str:
    return text if text else fallback


@dataclass(frozen=True)
class Unmatched:
    """A visible joint left without a partner: ``joint`` its index in its
    own skeleton, ``name`` its name, ``reason`` one sentence why."""

    joint: int
    name: str
    reason: str


@dataclass
class Matching:
    """Matched joints of A and B as parallel lists, in A's skeleton order.

    ``joints_a`` / ``joints_b`` (M,) int64 are indices into each model's
    skeleton (visible joints only), ``names_a`` / ``names_b`` their names;
    ``root`` is the index (into the M pairs) of the alignment root (see
    :data:`ALIGNS`), -1 when nothing matched.
    """

    joints_a: np.ndarray
    joints_b: np.ndarray
    names_a: list[str]
    names_b: list[str]
    unmatched_a: list[Unmatched]
    unmatched_b: list[Unmatched]
    root: int

    @property
    def count(self) -> int:
        return len(self.joints_a)

    def pairs(self) -> list[list[str]]:
        """``[[name_a, name_b], ...]``."""
        return [[a, b] for a, b in zip(self.names_a, self.names_b)]


def match_joints(model_a: Model, model_b: Model) -> Matching:
    """Match the visible joints of A and B by :func:`normalise_name` (see the
    module doc): one-to-one, the first of a duplicated name taking part."""
    firsts_a, unmatched_a = _named(model_a)
    firsts_b, unmatched_b = _named(model_b)
    names_a, names_b = model_a.skeleton.names, model_b.skeleton.names
    pairs = [(ja, firsts_b[key]) for key, ja in firsts_a.items() if key in firsts_b]
    pairs.sort()
    unmatched_a += [Unmatched(j, names_a[j], f"B has no joint named like it ('{key}')")
                    for key, j in firsts_a.items() if key not in firsts_b]
    unmatched_b += [Unmatched(j, names_b[j], f"A has no joint named like it ('{key}')")
                    for key, j in firsts_b.items() if key not in firsts_a]
    joints_a = np.array([a for a, _ in pairs], np.int64)
    joints_b = np.array([b for _, b in pairs], np.int64)
    return Matching(joints_a, joints_b, [names_a[j] for j in joints_a], [names_b[j] for j in joints_b],
                    sorted(unmatched_a, key=lambda u: u.joint), sorted(unmatched_b, key=lambda u: u.joint),
                    _shallowest(model_a, joints_a))


def matching_from_pairs(model_a: Model, model_b: Model, pairs: dict[str, str]) -> Matching:
    """A :class:`Matching` from given pairs (A joint name -> B joint name, e.g.
    a retarget's bone map) instead of names: in A's skeleton order; the
    visible joints of either side left out are reported as unmatched."""
    index_a = {n: j for j, n in enumerate(model_a.skeleton.names)}
    index_b = {n: j for j, n in enumerate(model_b.skeleton.names)}
    found = sorted((index_a[a], index_b[b]) for a, b in pairs.items() if a in index_a and b in index_b)
    joints_a = np.array([a for a, _ in found], np.int64)
    joints_b = np.array([b for _, b in found], np.int64)
    used_a, used_b = set(joints_a.tolist()), set(joints_b.tolist())
    names_a, names_b = model_a.skeleton.names, model_b.skeleton.names
    return Matching(joints_a, joints_b, [names_a[j] for j in joints_a], [names_b[j] for j in joints_b],
                    [Unmatched(int(j), names_a[j], "not in the bone map")
                     for j in model_a.skeleton.visible_indices() if int(j) not in used_a],
                    [Unmatched(int(j), names_b[j], "not in the bone map")
                     for j in model_b.skeleton.visible_indices() if int(j) not in used_b],
                    _shallowest(model_a, joints_a))


def _named(model: Model) -> tuple[dict[str, int], list[Unmatched]]:
    """Normalised name -> the first visible joint with it (skeleton order),
    and the later visible joints that share a name with an earlier one."""
    names = model.skeleton.names
    firsts: dict[str, int] = {}
    duplicates = []
    for joint in model.skeleton.visible_indices():
        joint = int(joint)
        key = normalise_name(names[joint])
        if key in firsts:
            duplicates.append(Unmatched(joint, names[joint], f"its name reads '{key}' like "
                                        f"{names[firsts[key]]}'s, which comes first and is used"))
        else:
            firsts[key] = joint
    return firsts, duplicates


def visible_depths(model: Model) -> np.ndarray:
    """(J,) int64: each joint's number of visible ancestors (hidden helpers not counted)."""
    skeleton = model.skeleton
    depth = np.zeros(skeleton.count, np.int64)
    for joint in range(skeleton.count):                 # parents come first
        parent = topology.visible_parent(skeleton.parents, skeleton.hidden, joint)
        if parent >= 0:
            depth[joint] = depth[parent] + 1
    return depth


def _shallowest(model: Model, joints: np.ndarray) -> int:
    if len(joints) == 0:
        return -1
    return int(np.argmin(visible_depths(model)[joints]))   # argmin: the first of a tie


# --- times -------------------------------------------------------------------------------------

def clip_duration(model: Model, clip: int) -> float | None:
    """Seconds of ``clip`` (an index of ``model.clips``), None for -1 (the rest pose)."""
    return float(model.clips[clip].duration) if clip >= 0 else None


def common_span(model_a: Model, clip_a: int, model_b: Model, clip_b: int) -> float:
    """Seconds both clips cover: the shorter duration; a rest pose (clip -1)
    does not limit it; 0 when both are rest poses."""
    durations = [d for d in (clip_duration(model_a, clip_a), clip_duration(model_b, clip_b))
                 if d is not None]
    return min(durations) if durations else 0.0


def frame_step(model: Model, clip: int) -> float:
    """A's default sample step in seconds: its clip's frame interval
    (``ClipLibrary.frame_seconds``: 1 / ticks per second for BVH and FBX,
    the finest median key spacing for glTF, Collada and X; 1/30 s when
    nothing moves)."""
    library = ClipLibrary.for_model(model)
    return float(library.frame_seconds[clip if clip >= 0 else library.clip_count])


def comparison_times(model_a: Model, clip_a: int, model_b: Model, clip_b: int,
                     times=None, fps: float | None = None) -> list[float]:
    """The seconds to compare at, within the common span (:func:`common_span`).

    ``times`` given: each clamped to [0, span], in the order given
    (duplicates kept).  Else every ``1 / fps`` seconds: ``k / fps`` for
    ``k = 0, 1, ...`` up to the span (its end included when within 1e-6 of a
    step of the grid, then clamped to it); ``fps`` None: A's frame step
    (:func:`frame_step`, e.g. 1/120 s for 01_01.bvh), so the times fall on
    A's keys.  A zero span gives ``[0.0]``.  Raises ValueError for both
    ``times`` and ``fps``, a non-positive or non-finite ``fps``, an empty
    ``times``, or more than :data:`MAX_TIMES` times.
    """
    span = common_span(model_a, clip_a, model_b, clip_b)
    if times is not None:
        if fps is not None:
            raise ValueError("give times or fps, not both")
        out = [min(max(float(t), 0.0), span) for t in times]
        if not out:
            raise ValueError("no times to compare at")
    else:
        if fps is not None and not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number of samples per second, not {fps}")
        step = 1.0 / float(fps) if fps is not None else frame_step(model_a, clip_a)
        last = int(np.floor(span / step + GRID_TOLERANCE)) if span > 0 else 0
        if last + 1 > MAX_TIMES:
            raise ValueError(f"{last + 1} sample times over {span:g} s (at most {MAX_TIMES}): "
                             f"use a lower fps")
        out = [min(k * step, span) for k in range(last + 1)]
    if len(out) > MAX_TIMES:
        raise ValueError(f"{len(out)} times (at most {MAX_TIMES})")
    return out


# --- posing, alignment, errors -------------------------------------------------------------------

class _Poser:
    """World positions of one model's joints at clip times, posed in chunks
    of :data:`CHUNK` rows (one reused group for one-time calls)."""

    def __init__(self, model: Model, clip: int):
        self.model = model
        self.library = ClipLibrary.for_model(model)
        self.index = clip if clip >= 0 else self.library.clip_count     # -1: the rest pose
        self.duration = float(self.library.durations[self.index])
        self.group = None

    def positions(self, seconds: np.ndarray) -> np.ndarray:
        """(T, J, 3) float64 world positions of every joint (times clamped to the clip)."""
        seconds = np.clip(np.asarray(seconds, np.float64), 0.0, self.duration)
        out = np.empty((len(seconds), self.model.skeleton.count, 3))
        for start in range(0, len(seconds), CHUNK):
            part = seconds[start:start + CHUNK]
            self.group = posing.pose_at(self.model, self.index, part, self.library, group=self.group)
            out[start:start + len(part)] = self.group.world[:, :, :3, 3]
        return out


def align_root(pa: np.ndarray, pb: np.ndarray, root: int) -> np.ndarray:
    """``pb`` (T, M, 3) translated at each time so that joint ``root`` lands on ``pa``'s."""
    return pb + (pa[:, root:root + 1] - pb[:, root:root + 1])


def rigid_fit(pa: np.ndarray, pb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per time, the rotation ``R`` (T, 3, 3) (det +1) and translation ``t``
    (T, 3) minimising ``sum_m |R pb_m + t - pa_m|^2`` (Kabsch) for ``pa``,
    ``pb`` (T, M, 3)."""
    ca, cb = pa.mean(axis=1), pb.mean(axis=1)
    h = np.einsum("tmi,tmj->tij", pb - cb[:, None], pa - ca[:, None])    # sum of b a^T
    u, _, vt = np.linalg.svd(h)
    v, ut = np.swapaxes(vt, 1, 2), np.swapaxes(u, 1, 2)
    d = np.where(np.linalg.det(v @ ut) < 0, -1.0, 1.0)                   # no reflection
    fix = np.tile(np.eye(3), (len(pa), 1, 1))
    fix[:, 2, 2] = d
    rotation = v @ fix @ ut
    return rotation, ca - np.einsum("tij,tj->ti", rotation, cb)


def align_rigid(pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """``pb`` (T, M, 3) moved at each time by its :func:`rigid_fit` onto ``pa``."""
    rotation, shift = rigid_fit(pa, pb)
    return np.einsum("tij,tmj->tmi", rotation, pb) + shift[:, None]


class Comparison:
    """Two models' clips set against each other: the :class:`Matching`,
    the alignment, and the errors at any times.  Built once (the window can
    keep one and ask :meth:`error_at` every frame).

    ``clip_a`` / ``clip_b`` are indices of each model's clips (-1: the rest
    pose).  Raises ValueError for an unknown ``align`` and
    :class:`~game.core.errors.ModelError` (naming both files) when no joint
    matches.
    """

    def __init__(self, model_a: Model, clip_a: int, model_b: Model, clip_b: int,
                 align: str = "none", matching: Matching | None = None, scale_b: float = 1.0):
        """``scale_b``: B's positions are multiplied by it (about the world
        origin) before aligning and measuring (a retarget's source shown at
        the character's size; 1: as posed)."""
        if align not in ALIGNS:
            raise ValueError(f"align must be one of {', '.join(ALIGNS)}, not {align!r}")
        self.model_a, self.model_b = model_a, model_b
        self.clip_a, self.clip_b = clip_a, clip_b
        self.align = align
        self.matching = matching if matching is not None else match_joints(model_a, model_b)
        if self.matching.count == 0:
            raise ModelError(model_a.source, _no_match_problem(model_a, model_b))
        self.span = common_span(model_a, clip_a, model_b, clip_b)
        self._posers = (_Poser(model_a, clip_a), _Poser(model_b, clip_b))
        self._visible_a = model_a.skeleton.visible_indices()
        self.scale_b = float(scale_b)

    def sample(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pa, pb, visible_a) at ``times`` (seconds, clamped to [0, span]):
        ``pa``, ``pb`` (T, M, 3) the matched joints' world positions, B's
        aligned onto A's; ``visible_a`` (T, V, 3) all of A's visible joints."""
        seconds = np.clip(np.atleast_1d(np.asarray(times, np.float64)), 0.0, self.span)
        all_a = self._posers[0].positions(seconds)
        pa = all_a[:, self.matching.joints_a]
        pb = self._posers[1].positions(seconds)[:, self.matching.joints_b] * self.scale_b
        if self.align == "root":
            pb = align_root(pa, pb, self.matching.root)
        elif self.align == "rigid":
            pb = align_rigid(pa, pb)
        return pa, pb, all_a[:, self._visible_a]

    def errors(self, times) -> np.ndarray:
        """(T, M) float64: ``|p_a - p_b|`` per time and matched pair, A's units."""
        pa, pb, _ = self.sample(times)
        return np.linalg.norm(pa - pb, axis=-1)

    def error_at(self, seconds: float) -> np.ndarray:
        """(J_a,) float64: every joint of A's error at ``seconds`` (clamped
        to the span), posed exactly there; NaN for joints of A that are not
        matched (hidden helpers, unmatched)."""
        return spread(self.errors([seconds])[0], self.matching.joints_a, self.model_a.skeleton.count)


def spread(values: np.ndarray, joints: np.ndarray, count: int) -> np.ndarray:
    """(count,) float64: ``values`` (M,) at ``joints``, NaN elsewhere."""
    out = np.full(count, np.nan)
    out[joints] = values
    return out


def _no_match_problem(model_a: Model, model_b: Model) -> str:
    def some(model):
        names = [model.skeleton.names[j] for j in model.skeleton.visible_indices()[:4]]
        return ", ".join(names) + (", ..." if len(model.skeleton.visible_indices()) > 4 else "") or "none"
    return (f"no joint matches a joint of {model_b.source} (names are compared lower-case, without "
            f"namespaces, mixamorig_/Bip01/DEF- prefixes and separators; "
            f"A has {some(model_a)}; B has {some(model_b)})")


# --- the report --------------------------------------------------------------------------------

@dataclass
class Report:
    """The outcome of :func:`compare`.

    ``times`` (T,) seconds as compared; ``errors`` (T, M) float64 in A's
    units, column ``m`` the pair ``m`` of ``matching``; ``skeleton_size``
    A's box diagonal (see the module doc), A's units.  The summaries below
    are views of ``errors``.
    """

    source_a: str
    source_b: str
    clip_a: str | None
    clip_b: str | None
    align: str
    times: np.ndarray
    matching: Matching
    errors: np.ndarray
    skeleton_size: float
    joint_count_a: int

    @property
    def per_time_max(self) -> np.ndarray:
        """(T,): at each time the largest error over the matched joints (the error strip)."""
        return self.errors.max(axis=1)

    @property
    def per_joint_max(self) -> np.ndarray:
        """(M,): each matched joint's largest error over the times."""
        return self.errors.max(axis=0)

    @property
    def max_index(self) -> tuple[int, int]:
        """(time index, pair index) of the largest error (the first of a tie, row-major)."""
        t, m = np.unravel_index(int(np.argmax(self.errors)), self.errors.shape)
        return int(t), int(m)

    @property
    def max_error(self) -> float:
        return float(self.errors.max())

    @property
    def max_time(self) -> float:
        return float(self.times[self.max_index[0]])

    @property
    def max_joint(self) -> str:
        """A's name of the joint with the largest error."""
        return self.matching.names_a[self.max_index[1]]

    @property
    def median_error(self) -> float:
        """Median over all (time, joint) pairs."""
        return float(np.median(self.errors))

    def relative(self, value: float) -> float | None:
        """``value`` / skeleton size; None when the size is 0."""
        return float(value) / self.skeleton_size if self.skeleton_size > 0 else None

    def error_at(self, seconds: float) -> np.ndarray:
        """(J_a,) float64: A's joints' errors at the compared time nearest
        ``seconds`` (the first in ``times`` on a tie; no posing: for the exact error
        between samples use :meth:`Comparison.error_at`); NaN where unmatched."""
        index = int(np.argmin(np.abs(self.times - float(seconds))))
        return spread(self.errors[index], self.matching.joints_a, self.joint_count_a)


def compare(model_a: Model, clip_a: int, model_b: Model, clip_b: int, times=None,
            align: str = "none", matching: Matching | None = None, scale_b: float = 1.0) -> Report:
    """The :class:`Report` of B against A at ``times`` (seconds, clamped to
    the common span; None: :func:`comparison_times`' default, every frame
    of A).  Raises as :class:`Comparison` does."""
    if times is None:
        times = comparison_times(model_a, clip_a, model_b, clip_b)
    comparison = Comparison(model_a, clip_a, model_b, clip_b, align, matching, scale_b)
    seconds = np.clip(np.atleast_1d(np.asarray(times, np.float64)), 0.0, comparison.span)
    if len(seconds) == 0:
        raise ValueError("no times to compare at")
    pa, pb, visible_a = comparison.sample(seconds)
    return Report(
        source_a=model_a.source, source_b=model_b.source,
        clip_a=_clip_name(model_a, clip_a), clip_b=_clip_name(model_b, clip_b),
        align=align, times=seconds, matching=comparison.matching,
        errors=np.linalg.norm(pa - pb, axis=-1), skeleton_size=box_diagonal(visible_a),
        joint_count_a=model_a.skeleton.count)


def box_diagonal(points: np.ndarray) -> float:
    """Length of the diagonal of the axis-aligned box around ``points`` (..., 3)
    (finite ones only); 0 for none."""
    flat = points.reshape(-1, 3)
    flat = flat[np.all(np.isfinite(flat), axis=1)]
    if len(flat) == 0:
        return 0.0
    return float(np.linalg.norm(flat.max(axis=0) - flat.min(axis=0)))


def _clip_name(model: Model, clip: int) -> str | None:
    return model.clips[clip].name if clip >= 0 else None


def report_json(report: Report) -> dict:
    """The JSON object of the module doc (plain Python types)."""
    matching = report.matching
    max_error, median = report.max_error, report.median_error
    root = matching.root if report.align == "root" else -1
    return {
        "a": os.path.basename(report.source_a),
        "b": os.path.basename(report.source_b),
        "clip_a": report.clip_a,
        "clip_b": report.clip_b,
        "align": report.align,
        "align_root": [matching.names_a[root], matching.names_b[root]] if root >= 0 else None,
        "times": [float(t) for t in report.times],
        "matched": matching.pairs(),
        "unmatched_a": [{"name": u.name, "reason": u.reason} for u in matching.unmatched_a],
        "unmatched_b": [{"name": u.name, "reason": u.reason} for u in matching.unmatched_b],
        "max_error": max_error,
        "max_error_relative": report.relative(max_error),
        "max_time": report.max_time,
        "max_joint": report.max_joint,
        "median_error": median,
        "median_error_relative": report.relative(median),
        "skeleton_size": report.skeleton_size,
        "per_time_max": report.per_time_max.tolist(),
        "per_joint_max": dict(zip(matching.names_a, report.per_joint_max.tolist())),
    }
