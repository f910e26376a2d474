"""The bone map of retargeting: which joint of a SOURCE motion (e.g. CMU BVH
mocap) drives which joint of a TARGET character, found automatically
(:func:`auto_map`) or read from a JSON file (:func:`load_map`).

A :class:`BoneMap` is one-to-one (no source joint drives two targets) and
names visible joints only: FBX helper nodes (``Skeleton.hidden``) are never
mapped.  Names are joint names as in the files; the map is in the target's
skeleton order.

**Canonical bones** (:data:`CANONICAL`): ``hips``, ``spine``, ``chest``,
``neck``, ``head`` and, per side ``l_`` / ``r_``: ``shoulder`` (the
clavicle), ``upper_arm``, ``forearm``, ``hand``, ``thigh``, ``shin``,
``foot``, ``toe`` and the fingers ``thumb1..3``, ``index1..3``,
``middle1..3``, ``ring1..3``, ``little1..3`` (1 nearest the hand).
``chest`` is the joint the arms hang from (Unity's UpperChest when a rig
has one); ``spine`` and ``neck`` are *segments*: every joint between the
hips and the chest, and between the chest and the head, however many a rig
has (CMU: LowerBack, Spine / Neck, Neck1; Mixamo: Spine, Spine1 / Neck;
BCN_Epileptic.X: four / two; Biped: two / none).  Rigs number their spines
differently (CMU's Spine is Mixamo's Spine1), so the torso is classified by
its structure, never by the names of spine joints.

**Classification** (:func:`classify`) of one skeleton, from its visible
joints, their rest pose and names:

1. *Limbs*: two children of one joint whose subtrees are of about the same
   size (ratio <= :data:`PAIR_RATIO`, at least :data:`MIN_LIMB` joints
   each) are a left/right pair.  The two largest such pairs, neither inside
   the other, are the legs and the arms: the legs are the pair that branches
   nearer to the joint both pairs descend from, and that joint is the
   ``hips``; the joint the arms branch from is the ``chest``.
2. *Head*: from the chest's largest other child, a chain of single children
   (end markers dropped: a leaf named ``EndSite_*`` (assimp's BVH end
   sites), ``*_End`` or ``*Nub``); the head is the first joint of it named
   like a head (:data:`SYNONYMS`), else its last joint (the joint where the
   face branches off, or the end of the chain).
3. *Sides* from the names (``L``/``R``, ``Left``/``Right`` as a word or a
   CamelCase part, ``_l``, ``.L``, ``l_``, ``Bip01 L ``: the majority of a
   limb's joints) or, when they say nothing, from the rest pose: up is hips
   to chest, forward the legs' last bones (foot to toe) across up (when
   they are vertical: +Z, or -Y for a Z-up rig), left is up x forward, and
   the limb whose joints lie further left is the left one.
4. *Limb bones* along each limb's main chain (the only child, or the child
   whose subtree is at least :data:`DOMINANCE` times any other's: twist
   bones are passed by, a hand's fingers stop it): names classified by
   :data:`SYNONYMS` first (an ambiguous name such as ``LeftShoulder``,
   clavicle in Mixamo and CMU, upper arm in ``Boxing_Toes.bvh`` beside a
   ``LeftCollar``, takes the bone its place in the chain suggests), then
   the chain's place: arms from the end (hand, forearm, upper arm,
   shoulder), legs from the end when they have four or more joints (toe,
   foot, shin, thigh; CMU's LHipJoint is left over), else from the start.
   Bones keep their order along the chain.  Fingers only by name, each
   below the hand or the same finger's previous bone.

Without two such pairs (not a humanoid) the names alone classify.

**Matching** (:func:`auto_map`), in three passes; a pair is taken only when
both joints are free, both or neither is an end marker, both lie in the
same region of their bodies (legs, arms, spine, ...; when both have one),
and it keeps ancestry: for every pair already taken, one target joint is
an ancestor of the other exactly when the source joints are.

1. ``name``: equal :func:`~game.analysis.compare.normalise_name` forms
   (one-to-one as in :func:`~game.analysis.compare.match_joints`) with equal
   classifications; joints of the spine and neck segments are left to 3.
2. ``synonym``: the same canonical bone on both sides (how is
   ``"topology"`` when one side's bone came from its structure, not its
   name).
3. ``topology``: *segments*: between two taken pairs, one an ancestor of the
   other, the free joints on each side's path are paired in order when
   their counts are equal, else by relative length: each joint's distance
   along the path (rest pose) as a fraction of the path's length, the
   shorter list placed into the longer in order with the least total
   difference.  *Tails*: below a taken pair, a single free child on each
   side is paired; several on each side are paired when they point the same
   way (rest directions in each body's frame, cosine >= :data:`SAME_WAY`,
   each the other's best).  *Above*: the hips' ancestors, nearest first.
   Repeated until nothing changes.  A pair found so whose names are equal
   anyway reads ``"name"`` (a model onto itself: every pair).

Joints without a counterpart stay unmapped (CMU's LHipJoint against a rig
whose legs hang from the hips, BCN_Epileptic.X's face); ``unmapped_*`` list
them.

**JSON** (:func:`save_map`, :func:`load_map`): one object, target joint ->
source joint, in the target's skeleton order; keys starting with ``//`` are
comments (the file's sides and the unmapped joints) and ignored.
"""
from __future__ import annotations

import difflib
import json
import os
import re
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from game.analysis.compare import match_joints, normalise_name
from game.anim import posing
from game.core import topology
from game.core.errors import ModelError, OutputError
from game.core.model import Model

SIDES = ("l", "r")
ARM = ("shoulder", "upper_arm", "forearm", "hand")
LEG = ("thigh", "shin", "foot", "toe")
FINGERS = ("thumb", "index", "middle", "ring", "little")
FINGER_BONES = tuple(f"{finger}{n}" for finger in FINGERS for n in (1, 2, 3))
TORSO = ("hips", "spine", "chest", "neck", "head")
SEGMENTS = ("spine", "neck")        # canonical names of segments (zero or more joints)
CANONICAL = TORSO + tuple(f"{side}_{bone}" for side in SIDES for bone in ARM + LEG + FINGER_BONES)
"""Every canonical bone name: the torso, then per side the arm, the leg and the fingers."""

PAIR_RATIO = 1.25       # largest ratio of subtree sizes of a left/right pair
MIN_LIMB = 3            # joints a limb's subtree has at least
DOMINANCE = 2.0         # a main child's subtree is this many times any sibling's
SAME_WAY = 0.9          # cosine of rest directions for tails paired by direction


def _finger_keys(finger: str, n: int) -> tuple[str, ...]:
    """Normalised names of finger bone ``n`` (1..3): ``index1``,
    ``index_01``, Mixamo ``HandIndex1``, Rigify ``f_index.01``, Biped
    ``Finger1`` / ``Finger11`` (Finger0 is the thumb)."""
    words = ("little", "pinky", "pinkie") if finger == "little" else (finger,)
    keys = [key for word in words for key in
            (f"{word}{n}", f"{word}0{n}", f"hand{word}{n}", f"f{word}0{n}", f"{word}finger{n}")]
    digit = FINGERS.index(finger)
    keys.append(f"finger{digit}" if n == 1 else f"finger{digit}{n - 1}")
    if finger == "thumb" and n == 1:
        keys.append("thumb")                                    # CMU: LThumb
    return tuple(keys)


SYNONYMS: dict[str, tuple[str, ...]] = {
    # torso (names without a side): only the hips and the head; the rest is structure
    "hips": ("hips", "hip", "pelvis", "becken"),
    "head": ("head", "kopf", "spine006"),                       # Rigify's head is spine.006
    # per side (names with a side): CMU/BVH, Mixamo, Unreal, Rigify, Biped (English, German), BCN
    "shoulder": ("shoulder", "clavicle", "collar", "collarbone", "clav", "schlsselbein", "schlüsselbein"),
    "upper_arm": ("arm", "upperarm", "uparm", "humerus", "oberarm", "shoulder"),
    "forearm": ("forearm", "lowerarm", "lowarm", "elbow", "unterarm"),
    "hand": ("hand", "wrist"),
    "thigh": ("upleg", "upperleg", "thigh", "hip", "femur", "oberschenkel"),
    "shin": ("leg", "lowerleg", "lowleg", "calf", "shin", "knee", "unterschenkel"),
    "foot": ("foot", "ankle", "fu", "fuss", "fuß"),
    "toe": ("toebase", "toe", "toes", "toe0", "ball", "zeh", "zeh0"),
    **{bone: _finger_keys(bone[:-1], int(bone[-1])) for bone in FINGER_BONES},
}
"""Canonical bone (without its side) -> normalised joint names (side marks
and namespace removed, :func:`~game.analysis.compare.normalise_name`) that
rigs use for it.  CMU and BVH: Hips, LeftUpLeg, LeftLeg, LeftFoot,
LeftToeBase, LeftShoulder, LeftArm, LeftForeArm, LeftHand, LThumb, LeftHip,
LeftKnee, LeftAnkle, LeftToes, LeftCollar, LeftElbow, LeftWrist; Mixamo:
the same plus LeftHandThumb1..; Unreal: pelvis, clavicle_l, upperarm_l,
lowerarm_l, hand_l, thigh_l, calf_l, foot_l, ball_l, thumb_01_l ..;
Rigify: shoulder.L, upper_arm.L, forearm.L, hand.L, thigh.L, shin.L,
foot.L, toe.L, thumb.01.L, f_index.01.L ..; 3ds Max Biped ("Bip01 L
Thigh", "Bip01 L Calf", "Bip01 L Toe0", "Bip01 L Clavicle", "Bip01 L
UpperArm", "Bip01 L Finger0", and the German Oberschenkel, Unterschenkel,
Fuß, Zeh0, Schlüsselbein, Oberarm, Unterarm, Kopf, Becken);
BCN_Epileptic.X: B_Hip_Left, B_Knee_Left, B_Ankle_Left, B_Toe_Left,
B_Clavicle_Left, B_UpperArm_Left, B_ForeArm_Left, B_Hand_Left,
B_Thumb1_Left.  A name listed under two bones (``shoulder``) is resolved
by its place in the chain.  Spine and neck names are not listed: see the
module doc."""

_TORSO_KEYS = ("hips", "head")
_BASES: dict[str, list[str]] = {}
for _bone, _keys in SYNONYMS.items():
    for _key in _keys:
        _BASES.setdefault(_key, []).append(_bone)

_TOKEN = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+")
_SIDE_WORDS = {"l": "l", "left": "l", "r": "r", "right": "r"}
_GENERIC_PREFIX = re.compile(r"^[\s_.\-]*(?:b|bn|bone|j|jnt|joint)[\s_.\-]+", re.IGNORECASE)
_END_WORDS = ("end", "nub")


# --- names ---------------------------------------------------------------------------------------

def _local_name(name: str) -> str:
    """``name`` without a namespace or path (after the last ``:`` or ``|``);
    the whole name when nothing follows."""
    tail = str(name).replace("|", ":").rsplit(":", 1)[-1]
    return tail if tail else str(name)


def name_side(name: str) -> tuple[str | None, str]:
    """(``"l"``, ``"r"`` or None, the normalised rest of the name).

    A side is a word ``L``, ``R``, ``Left``, ``Right`` (any case) set apart
    by separators or CamelCase (``LeftUpLeg``, ``LThumb``, ``thigh_l``,
    ``upper_arm.L``, ``Bip01 L Thigh``, ``B_Hip_Left``); words of both sides
    give None.  The rest drops the side words and a generic prefix (``B_``,
    ``bn_``, ``jnt_``, ...) and is :func:`normalise_name`'d: ``"upleg"``,
    ``"thumb"``, ``"thigh"``, ``"hip"``.
    """
    local = _local_name(name)
    spans, sides = [], set()
    for match in _TOKEN.finditer(local):
        side = _SIDE_WORDS.get(match.group().lower())
        if side:
            spans.append(match.span())
            sides.add(side)
    if len(sides) != 1:
        return None, normalise_name(_GENERIC_PREFIX.sub("", local) or local)
    rest = local
    for start, end in reversed(spans):
        rest = rest[:start] + "_" + rest[end:]
    rest = _GENERIC_PREFIX.sub("", rest) or rest
    return sides.pop(), normalise_name(rest)


def is_end_name(name: str) -> bool:
    """Whether ``name`` is an end marker's (a leaf that only shows where
    the last bone ends; only leaves count as such): assimp's BVH ``EndSite_<joint>``, ``End Site``, or a
    last word ``End`` / ``Nub`` (Mixamo ``HeadTop_End``, Blender
    ``Bone_end``, Biped ``Bip01 HeadNub``)."""
    if normalise_name(name).startswith("endsite"):
        return True
    words = _TOKEN.findall(_local_name(name))
    return bool(words) and words[-1].lower() in _END_WORDS


def _bases(key: str) -> list[str]:
    """Canonical bones (without side) a normalised name stands for, preferred first."""
    return _BASES.get(key, [])


# --- one skeleton ---------------------------------------------------------------------------------

class _Rig:
    """One model's visible joints: tree, rest positions (model units),
    subtree sizes and means, ancestors, end markers, names' sides."""

    def __init__(self, model: Model):
        skeleton = model.skeleton
        self.model = model
        self.names = list(skeleton.names)
        tree = topology.VisibleTree(skeleton.parents, skeleton.hidden)
        self.visible = [int(j) for j in tree.visible]
        self.parent = {int(j): int(p) for j, p in tree.parent.items()}
        self.children = {j: list(tree.children.get(j, [])) for j in self.visible}
        self.position = _rest_positions(model)
        self.ancestors = self._ancestors()
        self.size, self.mean = self._subtrees()
        self.side_key = {j: name_side(self.names[j]) for j in self.visible}
        self.end = {j for j in self.visible if not self.children[j] and is_end_name(self.names[j])}
        seen: set[str] = set()
        self.usable = set()            # the first visible joint of each name (a map is keyed by name)
        for j in self.visible:
            if self.names[j] not in seen:
                self.usable.add(j)
                seen.add(self.names[j])

    def _ancestors(self) -> dict[int, frozenset]:
        out: dict[int, frozenset] = {}
        for j in self.visible:                       # parents come first
            p = self.parent[j]
            out[j] = out[p] | {p} if p >= 0 else frozenset()
        return out

    def _subtrees(self) -> tuple[dict[int, int], dict[int, np.ndarray]]:
        size = {j: 1 for j in self.visible}
        total = {j: self.position[j].copy() for j in self.visible}
        for j in reversed(self.visible):
            p = self.parent[j]
            if p >= 0:
                size[p] += size[j]
                total[p] += total[j]
        return size, {j: total[j] / size[j] for j in self.visible}

    def inside(self, joint: int, root: int) -> bool:
        """Whether ``joint`` is ``root`` or below it."""
        return joint == root or root in self.ancestors[joint]

    def subtree(self, root: int) -> list[int]:
        return [j for j in self.visible if self.inside(j, root)]

    def main_child(self, joint: int) -> int:
        """The child a limb's chain goes on to (see :data:`DOMINANCE`), -1 at a branch or a leaf."""
        kids = sorted(self.children[joint], key=lambda c: -self.size[c])
        if len(kids) == 1 or (kids and self.size[kids[0]] >= DOMINANCE * self.size[kids[1]]):
            return kids[0]
        return -1


def _rest_positions(model: Model) -> np.ndarray:
    """(J, 3) float64 world positions of the rest pose, model units."""
    if model.skeleton.count == 0:
        return np.zeros((0, 3))
    return np.array(posing.pose_at(model, len(model.clips), [0.0]).world[0, :, :3, 3], np.float64)


def _chain(rig: _Rig, start: int, single: bool = False) -> list[int]:
    """``start`` and its main children (only children when ``single``), end markers dropped."""
    chain = [start]
    while True:
        kids = rig.children[chain[-1]]
        nxt = (kids[0] if len(kids) == 1 else -1) if single else rig.main_child(chain[-1])
        if nxt < 0:
            break
        chain.append(nxt)
    while chain and chain[-1] in rig.end:
        chain.pop()
    return chain


# --- the body: limbs, torso, sides ---------------------------------------------------------------

@dataclass
class _Body:
    """What :func:`_find_body` found: joints are indices into the skeleton."""

    hips: int
    chest: int
    head: int                                    # -1: none
    spine: list[int]
    neck: list[int]
    limbs: dict[str, list[int]] = field(default_factory=dict)   # "l_arm" ... -> main chain
    roots: dict[str, int] = field(default_factory=dict)         # "l_arm" ... -> subtree root
    axes: np.ndarray = field(default_factory=lambda: np.eye(3))  # rows: left, up, forward


def _limb_pairs(rig: _Rig) -> list[tuple[int, int, int]]:
    """Every (parent, child a, child b) of about equal subtrees, best first:
    larger, then more equal, then earlier."""
    found = []
    for p in rig.visible:
        kids = [c for c in rig.children[p] if rig.size[c] >= MIN_LIMB]
        for a, b in combinations(kids, 2):
            small, large = sorted((rig.size[a], rig.size[b]))
            if large <= PAIR_RATIO * small:
                found.append(((-small, large - small, p, a, b), (p, a, b)))
    return [pair for _, pair in sorted(found)]


def _two_pairs(rig: _Rig) -> tuple[tuple, tuple] | None:
    """(legs, arms) as (parent, a, b), or None without two separate pairs."""
    pairs = _limb_pairs(rig)
    if not pairs:
        return None
    first = pairs[0]
    for second in pairs[1:]:
        if not any(rig.inside(second[0], c) for c in first[1:]) and \
                not any(rig.inside(first[0], c) for c in second[1:]):
            return _legs_first(rig, first, second)
    return None


def _common_ancestor(rig: _Rig, a: int, b: int) -> int:
    line = rig.ancestors[a] | {a}
    while b >= 0 and b not in line:
        b = rig.parent[b]
    return b


def _legs_first(rig: _Rig, one: tuple, two: tuple) -> tuple[tuple, tuple] | None:
    """The pair branching nearer their common ancestor is the legs (ties: the smaller)."""
    top = _common_ancestor(rig, one[0], two[0])
    if top < 0:
        return None

    def key(pair):
        return (len(rig.ancestors[pair[0]]) - len(rig.ancestors[top]), rig.size[pair[1]], pair[0])
    return (one, two) if key(one) <= key(two) else (two, one)


def _head_chain(rig: _Rig, chest: int, arms: tuple) -> tuple[list[int], int]:
    """(neck joints, head) above ``chest``: see the module doc; ([], -1) without one."""
    others = [c for c in rig.children[chest] if c not in arms[1:]]
    if not others:
        return [], -1
    chain = _chain(rig, max(others, key=lambda c: (rig.size[c], -c)), single=True)
    if not chain:
        return [], -1
    for k, j in enumerate(chain):
        side, key = rig.side_key[j]
        if side is None and "head" in _bases(key):
            return chain[:k], j
    return chain[:-1], chain[-1]


def _path_between(rig: _Rig, top: int, bottom: int) -> list[int]:
    """Joints strictly between ``top`` and its descendant ``bottom``, top first."""
    path = []
    j = rig.parent[bottom] if bottom != top else -1
    while j >= 0 and j != top:
        path.append(j)
        j = rig.parent[j]
    return path[::-1]


def _find_body(rig: _Rig) -> _Body | None:
    """The humanoid structure of ``rig`` (see the module doc), or None."""
    found = _two_pairs(rig)
    if found is None:
        return None
    legs, arms = found
    hips = _common_ancestor(rig, legs[0], arms[0])
    chest = arms[0]
    neck, head = _head_chain(rig, chest, arms)
    body = _Body(hips, chest, head, _path_between(rig, hips, chest) if chest != hips else [], neck)
    leg_chains = [_chain(rig, c) for c in legs[1:]]
    body.axes = _axes(rig, body, leg_chains)
    for kind, pair, chains in (("leg", legs, leg_chains), ("arm", arms, [_chain(rig, c) for c in arms[1:]])):
        order = (0, 1) if _first_is_left(rig, pair[1], pair[2], body.axes[0]) else (1, 0)
        for side, k in zip(SIDES, order):
            body.limbs[f"{side}_{kind}"] = chains[k]
            body.roots[f"{side}_{kind}"] = pair[1 + k]
    return body


def _unit(vector: np.ndarray) -> np.ndarray | None:
    length = float(np.linalg.norm(vector))
    return vector / length if length > 1e-12 else None


def _axes(rig: _Rig, body: _Body, leg_chains: list[list[int]]) -> np.ndarray:
    """(3, 3) rows left, up, forward of the rest pose (see the module doc, step 3)."""
    pos = rig.position
    up = _unit(pos[body.chest] - pos[body.hips])
    if up is None and body.head >= 0:
        up = _unit(pos[body.head] - pos[body.hips])
    up = up if up is not None else np.array([0.0, 1.0, 0.0])
    ahead = np.zeros(3)
    for chain in leg_chains:
        if len(chain) >= 2:
            bone = pos[chain[-1]] - pos[chain[-2]]
            ahead += bone - np.dot(bone, up) * up
    forward = _unit(ahead) if np.linalg.norm(ahead) > 0.1 * _leg_scale(rig, leg_chains) else None
    for guess in (np.array([0.0, 0.0, 1.0]), np.array([0.0, -1.0, 0.0])):
        if forward is None:
            across = guess - np.dot(guess, up) * up
            forward = _unit(across) if np.linalg.norm(across) > 0.5 else None
    forward = forward if forward is not None else np.array([0.0, 0.0, 1.0])
    return np.array([np.cross(up, forward), up, forward])


def _leg_scale(rig: _Rig, leg_chains: list[list[int]]) -> float:
    """Length of the legs' last bones (model units), for what counts as no direction."""
    lengths = [np.linalg.norm(rig.position[c[-1]] - rig.position[c[-2]]) for c in leg_chains if len(c) >= 2]
    return float(sum(lengths))


def _side_votes(rig: _Rig, root: int) -> int:
    """Left-marked minus right-marked joint names in ``root``'s subtree."""
    sides = [rig.side_key[j][0] for j in rig.subtree(root)]
    return sides.count("l") - sides.count("r")


def _first_is_left(rig: _Rig, a: int, b: int, left: np.ndarray) -> bool:
    """Whether limb ``a`` (a subtree root) is the left one of the pair (a, b)."""
    va, vb = _side_votes(rig, a), _side_votes(rig, b)
    if va != vb and va * vb <= 0:            # the names disagree, or only one limb's speak
        return va > vb
    lateral = float(np.dot(rig.mean[a] - rig.mean[b], left))
    return lateral > 0 or (lateral == 0 and a < b)


# --- labels ----------------------------------------------------------------------------------------

@dataclass
class _Labels:
    """A skeleton's classification: joint -> canonical bone, how it was known, regions."""

    bone: dict[int, str] = field(default_factory=dict)
    by_name: dict[int, bool] = field(default_factory=dict)     # True: from its name, False: structure
    region: dict[int, str] = field(default_factory=dict)
    segment: set = field(default_factory=set)                  # joints of the spine and neck segments

    def put(self, joint: int, bone: str, from_name: bool) -> None:
        self.bone[joint] = bone
        self.by_name[joint] = from_name

    def joint_of(self) -> dict[str, int]:
        """Canonical bone -> joint, for single-joint bones (not the segments)."""
        return {b: j for j, b in self.bone.items() if b not in SEGMENTS}


def _label(rig: _Rig, body: _Body | None) -> _Labels:
    """Classify ``rig``'s joints (see the module doc): by its body, else by names alone."""
    labels = _Labels()
    if body is None:
        _label_by_names(rig, labels)
        return labels
    for joint, bone in ((body.hips, "hips"), (body.chest, "chest"), (body.head, "head")):
        if joint >= 0:
            side, key = rig.side_key[joint]
            labels.put(joint, bone, side is None and bone in _bases(key))
    for segment, joints in (("spine", body.spine), ("neck", body.neck)):
        for j in joints:
            labels.put(j, segment, False)
            labels.segment.add(j)
    for limb, chain in body.limbs.items():
        side, kind = limb.split("_")
        _label_limb(rig, labels, chain, side, ARM if kind == "arm" else LEG)
        if kind == "arm":
            hand = next((j for j in chain if labels.bone.get(j) == f"{side}_hand"), -1)
            if hand >= 0:
                _label_fingers(rig, labels, hand, side)
    labels.region = _regions(rig, body)
    return labels


def _name_candidates(rig: _Rig, joint: int, side: str, bones: tuple) -> list[str]:
    """Bones of ``bones`` that ``joint``'s name stands for, when its side (if any) is ``side``."""
    name_side_, key = rig.side_key[joint]
    if joint in rig.end or name_side_ not in (None, side):
        return []
    return [b for b in _bases(key) if b in bones]


def _structural_slots(chain: list[int], bones: tuple) -> dict[int, str]:
    """Chain joint -> bone by its place: from the end for arms and for legs
    of at least four joints, else from the start."""
    n = len(chain)
    shift = n - len(bones) if bones == ARM or n >= len(bones) else 0
    return {j: bones[k - shift] for k, j in enumerate(chain) if 0 <= k - shift < len(bones)}


def _label_limb(rig: _Rig, labels: _Labels, chain: list[int], side: str, bones: tuple) -> None:
    """Label a limb's main chain: names first (unambiguous ones first), then places, in order."""
    slots = _structural_slots(chain, bones)
    found: dict[int, str] = {}
    candidates = {j: _name_candidates(rig, j, side, bones) for j in chain}
    for ambiguous in (False, True):
        for j in chain:
            options = [b for b in candidates[j] if b not in found.values()]
            if j in found or not options or (len(candidates[j]) > 1) != ambiguous:
                continue
            found[j] = slots[j] if slots.get(j) in options else options[0]
    found = _in_order(chain, found, bones)
    named = dict(found)
    for j in chain:
        slot = slots.get(j)
        if j not in found and slot and slot not in found.values() and _fits(chain, found, j, slot, bones):
            found[j] = slot
    for j, bone in found.items():
        labels.put(j, f"{side}_{bone}", j in named)


def _in_order(chain: list[int], found: dict[int, str], bones: tuple) -> dict[int, str]:
    """``found`` without the labels that break the bones' order along the chain."""
    kept: dict[int, str] = {}
    last = -1
    for j in chain:
        if j in found and bones.index(found[j]) > last:
            kept[j] = found[j]
            last = bones.index(found[j])
    return kept


def _fits(chain: list[int], found: dict[int, str], joint: int, bone: str, bones: tuple) -> bool:
    """Whether ``bone`` at ``joint`` keeps the order of the labels ``found``."""
    place, index = chain.index(joint), bones.index(bone)
    return all((chain.index(j) < place) == (bones.index(b) < index) for j, b in found.items())


def _label_fingers(rig: _Rig, labels: _Labels, hand: int, side: str) -> None:
    """Finger bones below ``hand`` by name: bone 1 with no labelled finger
    between it and the hand, bone n below the same finger's bone n - 1."""
    for j in rig.subtree(hand)[1:]:
        for bone in _name_candidates(rig, j, side, FINGER_BONES):
            above = rig.parent[j]
            while above != hand and above not in labels.bone:
                above = rig.parent[above]
            previous = labels.bone.get(above, "") if above != hand else ""
            wanted = "" if bone.endswith("1") else f"{side}_{bone[:-1]}{int(bone[-1]) - 1}"
            if previous == wanted and f"{side}_{bone}" not in labels.bone.values():
                labels.put(j, f"{side}_{bone}", True)
                break


def _label_by_names(rig: _Rig, labels: _Labels) -> None:
    """Without a body: each joint's name alone (a side needed for limb bones), first come first."""
    for ambiguous in (False, True):
        for j in rig.visible:
            side, key = rig.side_key[j]
            bases = [b for b in _bases(key) if (b in _TORSO_KEYS) == (side is None)]
            options = [b if side is None else f"{side}_{b}" for b in bases]
            options = [b for b in options if b not in labels.bone.values()]
            if j in labels.bone or j in rig.end or not options or (len(bases) > 1) != ambiguous:
                continue
            labels.put(j, options[0], True)


def _regions(rig: _Rig, body: _Body) -> dict[int, str]:
    """Joint -> region: hips, pelvis (other joints below the hips), spine,
    chest, neck, head, l_leg, r_leg, l_arm, r_arm, or other (above the hips
    or outside their tree)."""
    start = {body.hips: "hips", body.chest: "chest", body.head: "head"}
    start.update({j: "spine" for j in body.spine})
    start.update({j: "neck" for j in body.neck})
    start.update({root: limb for limb, root in body.roots.items()})
    region: dict[int, str] = {}
    for j in rig.visible:
        parent = rig.parent[j]
        inherited = "other" if parent < 0 else region[parent]
        region[j] = start.get(j, "pelvis" if inherited == "hips" else inherited)
    return region


def classify(model: Model) -> dict[str, str]:
    """Visible joint name -> canonical bone (:data:`CANONICAL`) of
    ``model``, for the joints that have one, in skeleton order (see the
    module doc).  Every joint of a segment is ``"spine"`` or ``"neck"``;
    other bones name one joint each."""
    rig = _Rig(model)
    labels = _label(rig, _find_body(rig))
    return {rig.names[j]: labels.bone[j] for j in rig.visible if j in labels.bone}


# --- matching -----------------------------------------------------------------------------------

class _Side:
    """One side of the matching: its rig, body and labels."""

    def __init__(self, model: Model):
        self.rig = _Rig(model)
        self.body = _find_body(self.rig)
        self.labels = _label(self.rig, self.body)


class _Matcher:
    """Pairs taken so far (target joint -> source joint) and the rules a new one must keep."""

    def __init__(self, target: _Side, source: _Side):
        self.t, self.s = target, source
        self.pairs: dict[int, int] = {}
        self.used: dict[int, int] = {}
        self.how: dict[int, str] = {}
        self.structured = target.body is not None and source.body is not None

    def take(self, tj: int, sj: int, how: str) -> bool:
        """Take (tj, sj) when it keeps the rules (module doc, Matching); whether it did."""
        if not self._allowed(tj, sj):
            return False
        self.pairs[tj], self.used[sj], self.how[tj] = sj, tj, how
        return True

    def _allowed(self, tj: int, sj: int) -> bool:
        t, s = self.t, self.s
        if tj in self.pairs or sj in self.used or tj not in t.rig.usable or sj not in s.rig.usable:
            return False
        if (tj in t.rig.end) != (sj in s.rig.end):
            return False
        if self.structured and t.labels.region[tj] != s.labels.region[sj]:
            return False
        bt, bs = t.labels.bone.get(tj), s.labels.bone.get(sj)
        if bt and bs and bt != bs:
            return False
        return self._keeps_ancestry(tj, sj)

    def _keeps_ancestry(self, tj: int, sj: int) -> bool:
        at, as_ = self.t.rig.ancestors, self.s.rig.ancestors
        return all((xt in at[tj]) == (xs in as_[sj]) and (tj in at[xt]) == (sj in as_[xs])
                   for xt, xs in self.pairs.items())


def _by_name(matcher: _Matcher) -> None:
    """Pass 1: equal normalised names with equal classifications (not in the segments)."""
    t, s = matcher.t, matcher.s
    matching = match_joints(t.rig.model, s.rig.model)
    for tj, sj in zip(matching.joints_a.tolist(), matching.joints_b.tolist()):
        if matcher.structured and (tj in t.labels.segment or sj in s.labels.segment):
            continue
        if t.labels.bone.get(tj) == s.labels.bone.get(sj):
            matcher.take(tj, sj, "name")


def _by_synonym(matcher: _Matcher) -> None:
    """Pass 2: the same canonical bone on both sides."""
    t, s = matcher.t, matcher.s
    sources = s.labels.joint_of()
    for tj in t.rig.visible:
        bone = t.labels.bone.get(tj)
        if bone in sources and bone not in SEGMENTS:
            sj = sources[bone]
            named = t.labels.by_name[tj] and s.labels.by_name[sj]
            matcher.take(tj, sj, "synonym" if named else "topology")


def _by_topology(matcher: _Matcher) -> None:
    """Pass 3: segments, tails and the hips' ancestors, until nothing changes."""
    changed = True
    while changed:
        changed = _segments(matcher)
        changed = _tails(matcher) or changed
        changed = _above(matcher) or changed


def _free_path_up(rig: _Rig, joint: int, taken) -> tuple[list[int], int]:
    """(free joints above ``joint`` up to the nearest taken ancestor, top
    first; that ancestor or -1)."""
    path = []
    j = rig.parent[joint]
    while j >= 0 and j not in taken:
        path.append(j)
        j = rig.parent[j]
    return path[::-1], j


def _segments(matcher: _Matcher) -> bool:
    t, s = matcher.t.rig, matcher.s.rig
    changed = False
    for bt in sorted(matcher.pairs):
        bs = matcher.pairs[bt]
        path_t, at = _free_path_up(t, bt, matcher.pairs)
        path_s, as_ = _free_path_up(s, bs, matcher.used)
        if at < 0 or as_ < 0 or matcher.pairs.get(at) != as_ or not path_t or not path_s:
            continue
        ft, fs = _fractions(t, at, path_t, bt), _fractions(s, as_, path_s, bs)
        for i, k in _in_order_pairs(ft, fs):
            changed = matcher.take(path_t[i], path_s[k], _topology_how(t, path_t[i], s, path_s[k])) or changed
    return changed


def _topology_how(t: _Rig, tj: int, s: _Rig, sj: int) -> str:
    """How a pair found by topology reads: ``"name"`` when the names agree anyway."""
    return "name" if normalise_name(t.names[tj]) == normalise_name(s.names[sj]) else "topology"


def _fractions(rig: _Rig, top: int, path: list[int], bottom: int) -> np.ndarray:
    """Each path joint's distance from ``top`` along top -> path -> bottom
    (rest pose) over the whole length; evenly spaced when the length is 0."""
    points = rig.position[[top, *path, bottom]]
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    total = float(steps.sum())
    if total <= 1e-12:
        return np.arange(1, len(path) + 1) / (len(path) + 1)
    return np.cumsum(steps)[:-1] / total


def _in_order_pairs(ft: np.ndarray, fs: np.ndarray) -> list[tuple[int, int]]:
    """Index pairs (i into ``ft``, k into ``fs``), increasing in both: all
    of them when the lengths are equal, else the shorter list placed into
    the longer with the least sum of ``|ft[i] - fs[k]|`` (ties: earlier)."""
    if len(ft) == len(fs):
        return [(i, i) for i in range(len(ft))]
    swap = len(ft) > len(fs)
    short, long_ = (fs, ft) if swap else (ft, fs)
    n, m = len(short), len(long_)
    cost = np.full((n + 1, m + 1), np.inf)
    cost[0, :] = 0.0
    for i in range(1, n + 1):
        for k in range(i, m + 1):
            cost[i, k] = min(cost[i, k - 1], cost[i - 1, k - 1] + abs(short[i - 1] - long_[k - 1]))
    out, i, k = [], n, m
    while i > 0:
        if k > i and cost[i, k] == cost[i, k - 1]:
            k -= 1
        else:
            out.append((i - 1, k - 1))
            i, k = i - 1, k - 1
    out.reverse()
    return [(k, i) for i, k in out] if swap else out


def _tails(matcher: _Matcher) -> bool:
    t, s = matcher.t.rig, matcher.s.rig
    changed = False
    for tj in sorted(matcher.pairs):
        sj = matcher.pairs[tj]
        kids_t = [c for c in t.children[tj] if c not in matcher.pairs]
        kids_s = [c for c in s.children[sj] if c not in matcher.used]
        if len(kids_t) == 1 and len(kids_s) == 1:
            found = [(kids_t[0], kids_s[0])]
        elif kids_t and kids_s and matcher.structured:
            found = list(_same_way(matcher, tj, kids_t, sj, kids_s))
        else:
            found = []
        for ct, cs in found:
            changed = matcher.take(ct, cs, _topology_how(t, ct, s, cs)) or changed
    return changed


def _same_way(matcher: _Matcher, tj: int, kids_t: list[int], sj: int, kids_s: list[int]):
    """Children pairs pointing the same way (each the other's best, cosine >= SAME_WAY)."""
    dt = _directions(matcher.t, tj, kids_t)
    ds = _directions(matcher.s, sj, kids_s)
    cos = dt @ ds.T
    for i, k in enumerate(np.argmax(cos, axis=1)):
        if cos[i, k] >= SAME_WAY and int(np.argmax(cos[:, k])) == i:
            yield kids_t[i], kids_s[int(k)]


def _directions(side: _Side, parent: int, kids: list[int]) -> np.ndarray:
    """(K, 3) unit directions from ``parent`` to each child's subtree mean,
    in the body's frame (left, up, forward); zero where there is none."""
    rig = side.rig
    out = np.zeros((len(kids), 3))
    for k, c in enumerate(kids):
        unit = _unit(side.body.axes @ (rig.mean[c] - rig.position[parent]))
        if unit is not None:
            out[k] = unit
    return out


def _above(matcher: _Matcher) -> bool:
    if not matcher.structured:
        return False
    t, s = matcher.t, matcher.s
    tj, sj = t.body.hips, s.body.hips
    changed = False
    while matcher.pairs.get(tj) == sj:
        tj, sj = t.rig.parent[tj], s.rig.parent[sj]
        if tj < 0 or sj < 0 or not matcher.take(tj, sj, _topology_how(t.rig, tj, s.rig, sj)):
            break
        changed = True
    return changed


# --- the map ---------------------------------------------------------------------------------------

@dataclass
class BoneMap:
    """Target joint name -> source joint name (``pairs``, one-to-one, the
    target's skeleton order) and how each was found (``how``: ``"name"``,
    ``"synonym"``, ``"topology"`` or ``"file"``); the visible joints of each
    side left out, in skeleton order; ``target`` / ``source`` the models'
    files (for the table and the JSON comment)."""

    pairs: dict[str, str]
    how: dict[str, str]
    unmapped_target: list[str]
    unmapped_source: list[str]
    target: str = ""
    source: str = ""

    def table(self) -> list[str]:
        """Lines for ``--info``: a heading, one line per pair (target,
        source, how, in columns), then each side's unmapped joints ("none")."""
        wide_t = max([len("target"), *map(len, self.pairs)])
        wide_s = max([len("source"), *map(len, self.pairs.values())])
        lines = [f"bone map {_file(self.target)} <- {_file(self.source)}: {len(self.pairs)} joints mapped",
                 f"  {'target':<{wide_t}}  {'source':<{wide_s}}  how"]
        lines += [f"  {t:<{wide_t}}  {s:<{wide_s}}  {self.how.get(t, '')}" for t, s in self.pairs.items()]
        for side, names in (("target", self.unmapped_target), ("source", self.unmapped_source)):
            lines.append(f"unmapped in the {side} ({len(names)}): {', '.join(names) or 'none'}")
        return lines

    def to_json(self) -> dict:
        """``{"//": comment, "// unmapped target": "a, b", "// unmapped
        source": ..., target: source, ...}``: a plain mapping to edit by
        hand (keys starting with ``//`` are comments, :func:`load_map` skips them)."""
        out = {"//": f"bone map: target joint -> source joint (target {_file(self.target)}, "
                     f"source {_file(self.source)})"}
        if self.unmapped_target:
            out["// unmapped target"] = ", ".join(self.unmapped_target)
        if self.unmapped_source:
            out["// unmapped source"] = ", ".join(self.unmapped_source)
        out.update(self.pairs)
        return out


def _file(source: str) -> str:
    return os.path.basename(source) if source else "?"


def _bone_map(target: Model, source: Model, pairs: dict[int, int], how: dict[int, str]) -> BoneMap:
    """The :class:`BoneMap` of joint index pairs, in the target's order."""
    tn, sn = target.skeleton.names, source.skeleton.names
    used = set(pairs.values())
    return BoneMap(pairs={tn[t]: sn[pairs[t]] for t in sorted(pairs)},
                   how={tn[t]: how[t] for t in sorted(pairs)},
                   unmapped_target=[tn[j] for j in target.skeleton.visible_indices() if j not in pairs],
                   unmapped_source=[sn[j] for j in source.skeleton.visible_indices() if j not in used],
                   target=target.source, source=source.source)


def auto_map(target: Model, source: Model) -> BoneMap:
    """The bone map found automatically (module doc, Matching): names,
    synonyms, then topology.  Deterministic; a model onto itself gives the
    identity (each visible joint once, duplicated names excepted)."""
    matcher = _Matcher(_Side(target), _Side(source))
    _by_name(matcher)
    _by_synonym(matcher)
    _by_topology(matcher)
    return _bone_map(target, source, matcher.pairs, matcher.how)


# --- JSON files ------------------------------------------------------------------------------------

class _Pairs(list):
    """A JSON object as its (key, value) pairs, duplicates kept."""


def load_map(path: str, target: Model, source: Model) -> BoneMap:
    """Read a bone map file ``{"target joint": "source joint", ...}``
    (keys starting with ``//`` are comments); every pair's how is ``"file"``.

    Raises :class:`ModelError` (``path``, one line) when the file cannot be
    read, is not JSON or not one object, and naming every bad entry: a name
    that is not a visible joint of its side (with the nearest name, when
    there is one), a value that is not a string, a target given twice, a
    source used twice.
    """
    entries = _read_entries(path)
    tj = _joint_index(target)
    sj = _joint_index(source)
    problems, pairs, seen = [], {}, {}
    for key, value in entries:
        if key.startswith("//"):
            continue
        problem = _entry_problem(key, value, target, tj, source, sj, seen)
        if problem:
            problems.append(problem)
            continue
        seen.setdefault(value, []).append(key)
        pairs[tj[key]] = sj[value]
    problems += [f"'{value}' is the source of " + " and ".join(f"'{k}'" for k in keys)
                 for value, keys in seen.items() if len(keys) > 1]
    if problems:
        raise ModelError(path, "bone map: " + "; ".join(problems))
    return _bone_map(target, source, pairs, {t: "file" for t in pairs})


def _read_entries(path: str) -> list:
    """The (key, value) pairs of the file's one JSON object; ModelError otherwise."""
    try:
        with open(path, "rb") as handle:
            text = handle.read().decode("utf-8-sig")
    except OSError as error:
        raise ModelError(path, f"bone map: cannot read it ({error.strerror or error})") from None
    except UnicodeDecodeError as error:
        raise ModelError(path, f"bone map: not UTF-8 text ({error.reason} at byte {error.start})") from None
    try:
        data = json.loads(text, object_pairs_hook=_Pairs)
    except json.JSONDecodeError as error:
        raise ModelError(path, f"bone map: not JSON ({error.msg} at line {error.lineno} "
                               f"column {error.colno})") from None
    if not isinstance(data, _Pairs):
        raise ModelError(path, 'bone map: expected one JSON object {"target joint": "source joint", ...}, '
                               f"not {_json_kind(data)}")
    return list(data)


def _json_kind(value) -> str:
    if isinstance(value, _Pairs):
        return "an object"
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    return {str: "a string", list: "a list", int: "a number", float: "a number"}.get(type(value), "a value")


def _joint_index(model: Model) -> dict[str, int]:
    """Visible joint name -> its first visible joint."""
    out: dict[str, int] = {}
    for j in model.skeleton.visible_indices():
        out.setdefault(model.skeleton.names[j], int(j))
    return out


def _entry_problem(key: str, value, target: Model, tj: dict, source: Model, sj: dict,
                   seen: dict) -> str | None:
    """What is wrong with one entry (None: nothing); ``seen``: source -> targets so far."""
    if any(key in keys for keys in seen.values()):
        return f"'{key}' is given twice"
    bad = []
    if key not in tj:
        bad.append(_not_a_joint(key, target, tj))
    if not isinstance(value, str):
        bad.append(f"'{key}' maps to {_json_kind(value)}, not to a joint name")
    elif value not in sj:
        bad.append(_not_a_joint(value, source, sj))
    return "; ".join(bad) or None


def _not_a_joint(name: str, model: Model, joints: dict[str, int]) -> str:
    """``'name' is not a joint of <file> (did you mean 'X'?)``."""
    hidden = name in model.skeleton.names
    text = f"'{name}' is {'a hidden helper node' if hidden else 'not a joint'} of {_file(model.source)}"
    guess = _nearest_name(name, list(joints))
    return text + (f" (did you mean '{guess}'?)" if guess else "")


def _nearest_name(name: str, names: list[str]) -> str | None:
    """The joint name ``name`` most likely meant: the same normalised name, else the closest spelling."""
    key = normalise_name(name)
    same = [n for n in names if normalise_name(n) == key]
    if same:
        return same[0]
    close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
    return close[0] if close else None


def save_map(bone_map: BoneMap, path: str) -> None:
    """Write ``bone_map`` as indented JSON (:meth:`BoneMap.to_json`, the
    target's skeleton order); :class:`OutputError` when it cannot be written."""
    try:
        with open(path, "w", encoding="utf-8") as handle:
            json.dump(bone_map.to_json(), handle, indent=2, ensure_ascii=False)
            handle.write("\n")
    except OSError as error:
        raise OutputError(path, f"cannot write the bone map ({error.strerror or error})") from None
