"""Ghosts (onion skin): the first character's pose at N times before and
after now, as extra rows posed through the same sampling and propagation
as the characters, and never characters themselves.

Times are **seconds** of clip time.  :func:`ghost_times` is plain
arithmetic: for ``count`` (N) ghosts a side and a step of ``step`` seconds,
the past ghosts are at ``now - k * step`` and the future ones at ``now + k
* step`` (k = 1 .. N) *in playback direction*: playing backwards (speed <
0) the past lies at later clip times, as the motion trail has it.  Times
outside the clip wrap into it in loop mode (as the playback clock and the
trail do) and clamp to [0, duration] in clamp mode; a ghost whose time is
now's, or another nearer ghost's, is dropped (clamped at an end, or a short
loop wrapping round onto itself).  A ghost's alpha falls with its distance
from now: ``OPACITY * (N + 1 - k) / N``, from :data:`OPACITY` next to now
down to ``OPACITY / N``.

:class:`GhostSettings` is what the user sets (shown, N, the step and its
unit, frames of the clip's key interval or seconds) and the pure steps of
its keys; :class:`Ghosts` holds the settings and the posed ghost rows: a
private :class:`~game.anim.pose_store.CharacterGroup` of the character's
model (one paused row per ghost, at the character's placement, held in
place like the character when root motion is in place), which the pose
store keeps apart from its character groups (``PoseStore.ghosts``), so
nothing that walks the characters (picking, the inspector, the trail, the
timeline, the crowd, the working state of F5) ever sees a ghost.  The ghost
system (systems/animation/ghosts.py) asks for them every step (posed once
a frame, when read); the renderer draws them tinted (systems/render/ghosts.py)
with :class:`GhostMesh`, each mesh welded and, when large, simplified by
:func:`simplify`, since a ghost is drawn up to 2 * COUNT_LIMIT times a frame.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, replace

import numpy as np

from game.anim import clock, posing, root_motion
from game.anim.pose_store import CharacterGroup

DEFAULT_COUNT = 3            # ghosts before and after now: Maya's default (3 and 3)
COUNT_LIMIT = 10             # at most this many a side
UNITS = ("frames", "seconds")
STEPS = {"frames": (1, 2, 3, 5, 10, 20, 50),                  # the steps the keys walk through
         "seconds": (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)}
DEFAULT_UNIT, DEFAULT_STEP = "frames", 5
OPACITY = 0.6                # alpha of the ghosts next to now
SAME_SECONDS = 1e-7          # two ghost times closer than this are one pose


@dataclass(frozen=True)
class GhostSettings:
    """What the ghost keys set: ``shown``; ``count`` ghosts a side (1 ..
    COUNT_LIMIT); ``step`` between them in ``unit`` ("frames": the clip's
    frame interval, ``ClipLibrary.frame_seconds``; "seconds")."""

    shown: bool = False
    count: int = DEFAULT_COUNT
    step: float = DEFAULT_STEP
    unit: str = DEFAULT_UNIT

    def step_seconds(self, frame_seconds: float) -> float:
        """The step in seconds for a clip of ``frame_seconds`` per frame."""
        return self.step * frame_seconds if self.unit == "frames" else float(self.step)

    def text(self) -> str:
        """``"ghosts 3+3 every 5 frames"`` / ``"ghosts 2+2 every 0.1 s"`` (the HUD's words)."""
        if self.unit == "frames":
            every = f"{self.step:g} frame" + ("" if self.step == 1 else "s")
        else:
            every = f"{self.step:g} s"
        return f"ghosts {self.count}+{self.count} every {every}"

    # --- what the keys do (each returns the new settings)
    def toggled(self) -> "GhostSettings":
        return replace(self, shown=not self.shown)

    def counted(self, delta: int) -> "GhostSettings":
        """``delta`` more ghosts a side (kept in 1 .. COUNT_LIMIT); shows them."""
        return replace(self, shown=True, count=int(min(max(self.count + delta, 1), COUNT_LIMIT)))

    def stepped(self, delta: int) -> "GhostSettings":
        """The next larger (``delta`` +1) or smaller (-1) step of ``STEPS[unit]``
        (an off-ladder step goes to the nearest rung first); shows them."""
        ladder = STEPS[self.unit]
        here = _nearest(ladder, self.step)
        if ladder[here] == self.step or (ladder[here] < self.step) == (delta > 0):
            here += delta
        return replace(self, shown=True, step=ladder[min(max(here, 0), len(ladder) - 1)])

    def switched(self, frame_seconds: float) -> "GhostSettings":
        """The other unit, the step its rung nearest to the same seconds
        (for a clip of ``frame_seconds`` per frame); shows them."""
        unit = UNITS[1 - UNITS.index(self.unit)]
        seconds = self.step_seconds(frame_seconds)
        target = seconds / frame_seconds if unit == "frames" else seconds
        ladder = STEPS[unit]
        return replace(self, shown=True, unit=unit, step=ladder[_nearest(ladder, target)])


def _nearest(ladder, value: float) -> int:
    """Index of the rung of ``ladder`` nearest to ``value`` by ratio."""
    value = max(float(value), 1e-12)
    return int(np.argmin([abs(np.log(rung / value)) for rung in ladder]))


@dataclass(frozen=True)
class GhostTimes:
    """The ghosts around one moment, farthest from now first (the draw
    order: nearer ghosts blend over farther ones).  ``times`` (m,) clip
    seconds to pose; ``offsets`` (m,) seconds from now in playback time
    (negative: the past); ``past`` (m,) bool; ``alpha`` (m,) 0..1."""

    times: np.ndarray
    offsets: np.ndarray
    past: np.ndarray
    alpha: np.ndarray

    def __len__(self) -> int:
        return len(self.times)


def fade(k: np.ndarray, count: int) -> np.ndarray:
    """Alpha of the k-th ghost from now (1 .. ``count``): OPACITY * (count + 1 - k) / count."""
    return OPACITY * (count + 1 - np.asarray(k, np.float64)) / max(count, 1)


def ghost_times(seconds: float, duration: float, loop: bool, speed: float, count: int,
                step: float) -> GhostTimes:
    """The ghosts of a character at ``seconds`` of a clip of ``duration``
    seconds (see the module docstring): ``count`` a side, ``step`` seconds
    apart, wrapped (``loop``) or clamped, de-duplicated against now and
    each other (the ghost nearer to now stays; at equal distance the past
    one), ``speed`` < 0 puts the past at later clip times.  No ghosts for
    a zero-length clip (the rest pose), ``count`` < 1 or ``step`` <= 0."""
    count = int(count)
    if not (duration > 0 and count >= 1 and step > 0):
        empty = np.zeros(0)
        return GhostTimes(empty, empty, np.zeros(0, bool), empty)
    now = min(max(float(seconds), 0.0), float(duration))
    direction = -1.0 if speed < 0 else 1.0
    k = np.repeat(np.arange(1, count + 1), 2)                    # nearest first, past before future
    offsets = np.tile([-1.0, 1.0], count) * k * step
    raw = now + direction * offsets
    times = clock.clip_times(raw, duration, loop)
    kept = _distinct(times, now, duration, loop)
    order = kept[::-1]                                            # farthest first
    return GhostTimes(times[order], offsets[order], offsets[order] < 0, fade(k[order], count))


def _distinct(times: np.ndarray, now: float, duration: float, loop: bool) -> np.ndarray:
    """Indices of ``times`` (nearest to now first) whose pose differs from
    now's and from every earlier one's (a loop's ends are one pose)."""
    moments = np.concatenate([[now], times])
    gaps = np.abs(moments[:, None] - moments[None, :])
    if loop:
        gaps = np.minimum(gaps, duration - gaps)
    earlier = np.tril(np.ones(gaps.shape, bool), -1)            # j before i (now first of all)
    same = ((gaps <= SAME_SECONDS) & earlier).any(axis=1)[1:]
    return np.flatnonzero(~same)


@dataclass(frozen=True)
class _Request:
    """What to pose the ghosts from: a character's state at one step."""

    source: CharacterGroup
    clip: int
    seconds: float
    loop: bool
    speed: float
    placement: np.ndarray
    hold: np.ndarray | None          # where it is held in place; None: not in place
    reference: bool | None


class Ghosts:
    """The ghost settings and the ghost rows posed from one character.

    ``group``: the posed ghosts, a :class:`CharacterGroup` of the
    character's model, one paused row per ghost (``world`` as a
    character's, at the character's placement); ``times``, ``past`` and
    ``alpha`` (m,) per row, from :func:`ghost_times`; ``count`` the rows
    shown (0 while the ghosts are off or there is nothing to show).  The
    group is kept and resized, not rebuilt, while the model stays.

    :meth:`request` takes the character's state of a step and the rows are
    posed when next read (so a frame of several fixed steps poses them
    once, for its last step); :meth:`pose` poses at once.
    """

    def __init__(self, settings: GhostSettings | None = None):
        self.settings = settings if settings is not None else GhostSettings()
        self._group: CharacterGroup | None = None
        self._times = ghost_times(0.0, 0.0, True, 1.0, 0, 0.0)
        self._pending: _Request | None = None

    @property
    def group(self) -> CharacterGroup | None:
        self._flush()
        return self._group

    @property
    def times(self) -> GhostTimes:
        self._flush()
        return self._times

    @property
    def count(self) -> int:
        group = self.group
        return 0 if group is None else group.count

    @property
    def past(self) -> np.ndarray:
        return self.times.past

    @property
    def alpha(self) -> np.ndarray:
        return self.times.alpha

    def hide(self) -> None:
        """No ghosts shown (the rows are kept for next time)."""
        self._pending = None
        if self._group is not None:
            self._resize(self._group, 0, 0)
        self._times = ghost_times(0.0, 0.0, True, 1.0, 0, 0.0)

    def request(self, source: CharacterGroup, row: int, in_place: bool = False,
                reference: bool | None = None) -> None:
        """Pose the ghosts of character ``row`` of ``source`` as it is now
        (when next read): its clip, time, loop mode and speed sign; at its
        placement; with ``in_place`` held in place as the character is
        (``source.hold[row]``, or where its motion root is now when in
        place has not begun for it).  ``reference`` as for
        :func:`game.anim.posing.pose`."""
        self._pending = _Request(source, int(source.clip[row]), float(source.seconds[row]),
                                 bool(source.loop[row]), float(source.speed[row]),
                                 source.placement[row].copy(), _hold(source, row) if in_place else None,
                                 reference)

    def pose(self, source: CharacterGroup, row: int, in_place: bool = False,
             reference: bool | None = None) -> None:
        """:meth:`request`, posed at once."""
        self.request(source, row, in_place, reference)
        self._flush()

    def _flush(self) -> None:
        request, self._pending = self._pending, None
        if request is None:
            return
        source, clip = request.source, request.clip
        library = source.library
        step = self.settings.step_seconds(float(library.frame_seconds[clip]))
        self._times = ghost_times(request.seconds, float(library.durations[clip]), request.loop,
                                  request.speed, self.settings.count, step)
        group = self._group
        if group is None or group.model is not source.model or group.library is not library \
                or group.dtype != source.dtype:
            group = self._group = CharacterGroup(source.model, library, source.dtype)
        self._resize(group, len(self._times), clip)
        if not group.count:
            return
        group.clip[:] = clip
        group.seconds[:] = self._times.times
        group.placement[:] = request.placement
        posing.pose(group, reference=request.reference)
        if request.hold is not None:
            group.hold[:] = request.hold
            root_motion.hold_in_place(group)

    @staticmethod
    def _resize(group: CharacterGroup, rows: int, clip: int) -> None:
        while group.count > rows:
            group.remove(group.slots[-1])
        while group.count < rows:
            group.add(clip, 0.0, playing=False, loop=False)


def _hold(source: CharacterGroup, row: int) -> np.ndarray:
    """Where character ``row`` of ``source`` holds its motion root (world):
    its ``hold``, or its motion root now while that is not set yet."""
    hold = source.hold[row]
    if not np.isnan(hold[0]):
        return hold.copy()
    root = int(root_motion.motion_roots(source)[source.clip[row]])
    return source.world[row, root, :3, 3].astype(np.float64)


@dataclass(frozen=True)
class GhostMesh:
    """A mesh as its ghosts draw it: lighter than the character's, since a
    ghost is a translucent tint drawn up to 2 * COUNT_LIMIT times a frame.

    Vertices at one place with the same influences and morph deltas are
    welded into one (flat-shading splits go; normals averaged: smooth
    shading, and ghosts have no texture), then a mesh of more than
    :data:`GHOST_TRIANGLES` triangles (up to :data:`SIMPLIFY_LIMIT`, without
    morph targets) is simplified to about 1 / :data:`GHOST_SHARE` of them by
    :func:`simplify` (edge collapses that keep the shape and the skinning).

    ``vertices``, ``normals`` (V', 3), in the mesh's node space; ``joints``,
    ``weights`` (V', 4) as :func:`game.anim.skinning.pack_weights` packs
    them; ``faces`` (F', 3), wound as the file's; ``morph_positions``,
    ``morph_normals`` (T, V', 3); ``front``: which way the file's faces wind
    seen from outside, by its normals: "ccw", "cw", or None when they do not
    agree (then no face may be culled).
    """

    vertices: np.ndarray
    normals: np.ndarray
    joints: np.ndarray
    weights: np.ndarray
    faces: np.ndarray
    morph_positions: np.ndarray
    morph_normals: np.ndarray
    front: str | None


AGREE = 0.98             # the share of faces that must wind one way for the mesh to count as wound so
GHOST_TRIANGLES = 500    # meshes with more triangles are simplified for the ghosts ...
GHOST_SHARE = 4          # ... to about 1 / GHOST_SHARE of them (never below GHOST_TRIANGLES) ...
SIMPLIFY_LIMIT = 20_000  # ... up to this many (it takes ~50 us a triangle, once: welded only above)


def ghost_mesh(mesh, joints: np.ndarray, weights: np.ndarray) -> GhostMesh:
    """The :class:`GhostMesh` of ``mesh`` (a game.core.model.Mesh) with its
    packed ``joints`` and ``weights`` (V, 4)."""
    count = len(mesh.vertices)
    vertices = np.asarray(mesh.vertices, np.float64)
    normals = np.asarray(mesh.normals, np.float64)
    normals = np.where(np.isfinite(normals), normals, 0.0)
    faces = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    morphs = [np.asarray(deltas, np.float32).reshape(-1, count, 3) if mesh.morph_count
              else np.zeros((0, count, 3), np.float32) for deltas in (mesh.morph_positions, mesh.morph_normals)]
    joints, weights = np.asarray(joints), np.asarray(weights, np.float32)
    front = _winding(vertices, normals, faces)
    key = np.hstack([vertices, joints, weights, np.moveaxis(morphs[0], 0, 1).reshape(count, -1)])
    _, first, label = np.unique(key, axis=0, return_index=True, return_inverse=True)
    label = label.reshape(-1)
    welded_normals = np.zeros((len(first), 3))
    np.add.at(welded_normals, label, normals)
    length = np.linalg.norm(welded_normals, axis=1, keepdims=True)
    welded_normals = np.where(length > 1e-12, welded_normals / np.maximum(length, 1e-12), 0.0)
    keep, faces = first, _surviving(label[faces])
    target = max(GHOST_TRIANGLES, len(faces) // GHOST_SHARE)
    if target < len(faces) <= SIMPLIFY_LIMIT and not mesh.morph_count:
        kept, faces = simplify(vertices[first], faces, joints[first], weights[first], target)
        keep, welded_normals = first[kept], welded_normals[kept]
    return GhostMesh(vertices[keep].astype(np.float32), welded_normals.astype(np.float32), joints[keep],
                     weights[keep], faces.astype(np.uint32), morphs[0][:, keep], morphs[1][:, keep], front)


def _surviving(faces: np.ndarray) -> np.ndarray:
    """``faces`` (F, 3) without the collapsed ones (two corners one vertex)
    and without repeats of one triangle wound the same way (a triangle and
    its reverse, the two sides of a sheet, both stay)."""
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
    turn = np.argmin(faces, axis=1)[:, None]                     # smallest corner first, order kept
    rotated = np.take_along_axis(faces, (turn + np.arange(3)) % 3, axis=1)
    _, first = np.unique(rotated, axis=0, return_index=True)
    return faces[np.sort(first)]


def _winding(vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray) -> str | None:
    """"ccw" when (nearly) every face's counter-clockwise normal points the
    way its vertices' normals do, "cw" when (nearly) every one points
    against them, else None."""
    if not len(faces):
        return None
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    side = np.einsum("ij,ij->i", np.cross(b - a, c - a), normals[faces].sum(axis=1))
    decided = side[side != 0]
    if not len(decided):
        return None
    outward = float(np.mean(decided > 0))
    return "ccw" if outward >= AGREE else "cw" if outward <= 1 - AGREE else None


# --- simplification: half-edge collapses ordered by quadric error (Garland & Heckbert 1997)

SKIN_COST = 1e-3         # a full change of bone costs as much as lying 3 % of the mesh's size off its planes
FLIP_COS = 0.2           # a collapse may not turn a face by more than ~78 degrees


def simplify(vertices: np.ndarray, faces: np.ndarray, joints: np.ndarray, weights: np.ndarray,
             target: int) -> tuple[np.ndarray, np.ndarray]:
    """Collapse edges of a welded triangle mesh until at most ``target``
    faces are left (or no collapse is allowed): ``(kept (V',) indices of
    the vertices left, faces (F', 3) numbered among them)``.

    Each collapse moves a vertex onto a neighbour (which keeps its place
    and its influences: skinning stays exact at every vertex left), the
    cheapest first by the squared distance from the planes of both
    vertices' faces plus ``SKIN_COST`` * the squared difference of their
    skin weights (times the mesh's size squared, so vertices of different
    bones, whose weights differ most, merge last).  Border vertices stay;
    a collapse that would fold a face over (turn it by more than
    ``acos(FLIP_COS)``) or pinch the surface (more than two shared
    neighbours) waits.  Faces keep their winding."""
    mesh = _Collapsing(vertices, faces, joints, weights)
    mesh.run(target)
    return mesh.result()


class _Collapsing:
    """The mutable mesh of :func:`simplify` (pure Python: small meshes, once)."""

    def __init__(self, vertices, faces, joints, weights):
        self.points = [tuple(p) for p in np.asarray(vertices, np.float64)]
        self.faces = [list(f) for f in np.asarray(faces, np.int64)]
        self.alive = [True] * len(self.faces)
        self.count = len(self.faces)
        self.skin = [{j: w for j, w in zip(js.tolist(), ws.tolist()) if w > 0}      # unused slots: joint 0
                     for js, ws in zip(np.asarray(joints), np.asarray(weights))]
        self.skin_norm = (np.asarray(weights, np.float64) ** 2).sum(axis=1).tolist()
        size = float(np.ptp(np.asarray(vertices), axis=0).max()) if len(vertices) else 1.0
        self.skin_scale = SKIN_COST * max(size, 1e-12) ** 2
        self.around = [set() for _ in self.points]            # vertex -> its faces
        for index, face in enumerate(self.faces):
            for v in face:
                self.around[v].add(index)
        self.quadrics = self._quadrics(np.asarray(vertices, np.float64), np.asarray(faces, np.int64))
        self.border = self._border()
        self.stamp = [0] * len(self.points)
        self.heap = self._first_heap(np.asarray(vertices, np.float64), np.asarray(faces, np.int64),
                                     np.asarray(joints), np.asarray(weights, np.float64))

    def _first_heap(self, vertices, faces, joints, weights) -> list:
        """Every allowed collapse of the mesh as it is, costed at once (as :meth:`_cost`)."""
        edges = np.unique(np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]),
                                  axis=1), axis=0)
        moves = np.concatenate([edges, edges[:, ::-1]])                 # (u, onto)
        moves = moves[~np.isin(moves[:, 0], np.fromiter(self.border, np.int64, len(self.border)))]
        u, v = moves[:, 0], moves[:, 1]
        q = np.asarray(self.quadrics)[u] + np.asarray(self.quadrics)[v]
        x, y, z = vertices[v].T
        error = (q[:, 0] * x * x + 2 * q[:, 1] * x * y + 2 * q[:, 2] * x * z + 2 * q[:, 3] * x
                 + q[:, 4] * y * y + 2 * q[:, 5] * y * z + 2 * q[:, 6] * y + q[:, 7] * z * z
                 + 2 * q[:, 8] * z + q[:, 9])
        same = joints[u][:, :, None] == joints[v][:, None, :]           # (n, 4, 4)
        cross = np.einsum("ni,nj,nij->n", weights[u], weights[v], same)
        skin = (weights[u] ** 2).sum(axis=1) + (weights[v] ** 2).sum(axis=1) - 2 * cross
        cost = np.maximum(error, 0.0) + self.skin_scale * np.maximum(skin, 0.0)
        heap = list(zip(cost.tolist(), u.tolist(), v.tolist(), [0] * len(u), [0] * len(u)))
        heapq.heapify(heap)
        return heap

    @staticmethod
    def _quadrics(vertices, faces) -> list[list[float]]:
        """Per vertex: the sum of its faces' plane quadrics (area-weighted),
        as the 10 numbers of a symmetric 4x4."""
        a, b, c = (vertices[faces[:, k]] for k in range(3))
        normal = np.cross(b - a, c - a)                          # length: twice the area
        area = np.linalg.norm(normal, axis=1, keepdims=True)
        unit = normal / np.maximum(area, 1e-30)
        plane = np.hstack([unit, -np.einsum("ij,ij->i", unit, a)[:, None]])
        rows, cols = np.triu_indices(4)
        per_face = (plane[:, rows] * plane[:, cols]) * (0.5 * area)
        total = np.zeros((len(vertices), 10))
        for k in range(3):
            np.add.at(total, faces[:, k], per_face)
        return total.tolist()

    def _border(self) -> set[int]:
        """Vertices on an edge with one face (an open border)."""
        edges: dict = {}
        for face in self.faces:
            for k in range(3):
                edge = tuple(sorted((face[k], face[k - 1])))
                edges[edge] = edges.get(edge, 0) + 1
        return {v for edge, n in edges.items() if n == 1 for v in edge}

    def _neighbours(self, v: int) -> set[int]:
        return {w for f in self.around[v] for w in self.faces[f]} - {v}

    def _cost(self, u: int, v: int) -> float:
        """The error of moving u onto v."""
        a0, a1, a2, a3, a4, a5, a6, a7, a8, a9 = map(float.__add__, self.quadrics[u], self.quadrics[v])
        x, y, z = self.points[v]
        error = (x * (a0 * x + 2 * (a1 * y + a2 * z + a3)) + y * (a4 * y + 2 * (a5 * z + a6))
                 + z * (a7 * z + 2 * a8) + a9)
        sv = self.skin[v]
        cross = sum([w * sv.get(j, 0.0) for j, w in self.skin[u].items()])
        skin = self.skin_norm[u] + self.skin_norm[v] - 2 * cross
        return max(error, 0.0) + self.skin_scale * max(skin, 0.0)

    def _push_edges(self, v: int) -> None:
        for w in self._neighbours(v):
            for u, onto in ((v, w), (w, v)):
                if u not in self.border:
                    heapq.heappush(self.heap, (self._cost(u, onto), u, onto, self.stamp[u], self.stamp[onto]))

    def _allowed(self, u: int, v: int) -> bool:
        """No pinch (at most two shared neighbours) and no face folded over."""
        if len(self._neighbours(u) & self._neighbours(v)) > 2:
            return False
        pv = self.points[v]
        for f in self.around[u]:
            face = self.faces[f]
            if v in face:
                continue
            before = _normal(*(self.points[w] for w in face))
            after = _normal(*(pv if w == u else self.points[w] for w in face))
            length = (_dot(before, before) * _dot(after, after)) ** 0.5
            if length <= 0 or _dot(before, after) < FLIP_COS * length:
                return False
        return True

    def run(self, target: int) -> None:
        while self.count > target and self.heap:
            _, u, v, stamp_u, stamp_v = heapq.heappop(self.heap)
            if stamp_u != self.stamp[u] or stamp_v != self.stamp[v] or not self.around[u]:
                continue
            if not self._allowed(u, v):
                continue
            self._collapse(u, v)

    def _collapse(self, u: int, v: int) -> None:
        for f in list(self.around[u]):
            face = self.faces[f]
            if v in face:                                       # the edge's faces go
                self.alive[f] = False
                self.count -= 1
                for w in face:
                    self.around[w].discard(f)
            else:
                face[face.index(u)] = v
                self.around[v].add(f)
        self.around[u] = set()
        self.quadrics[v] = [x + y for x, y in zip(self.quadrics[u], self.quadrics[v])]
        self.stamp[u] += 1
        self.stamp[v] += 1
        self._push_edges(v)

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        faces = np.array([f for f, alive in zip(self.faces, self.alive) if alive], np.int64).reshape(-1, 3)
        kept = np.unique(faces)
        renumber = np.full(len(self.points), -1, np.int64)
        renumber[kept] = np.arange(len(kept))
        return kept, _surviving(renumber[faces])


def _normal(a, b, c):
    ab = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    ac = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
    return (ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0])


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
