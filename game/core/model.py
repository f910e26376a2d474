"""Plain loaded data: a skeleton, its clips and its meshes.  No ctypes, no GL.

Units are the file's own; times are seconds; quaternions are w, x, y, z.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from game.core import topology
from game.core.errors import ModelError

FBX_HELPER_MARK = "_$AssimpFbx$_"
DEFAULT_TICKS_PER_SECOND = 25.0   # a clip's rate when its file says 0 (or nothing usable)


@dataclass
class Skeleton:
    """Joints in parent-first (depth-first file) order: ``parents[i] < i``.

    ``rest_*`` are each joint's local transform (its node's matrix) as VQS;
    ``rest_matrix`` keeps the node matrix exactly.  ``root_base`` holds, for
    every joint, the world transform of the node above the skeleton that it
    hangs from (identity when the root is the scene root); it only matters
    for roots (``parents == -1``).  ``hidden`` marks assimp's FBX helper
    nodes (``<name>_$AssimpFbx$_<part>``): they take part in the hierarchy
    but are not shown or exported.
    """

    names: list[str]
    parents: np.ndarray          # int32 (J,)
    rest_translation: np.ndarray  # (J, 3)
    rest_rotation: np.ndarray     # (J, 4) w, x, y, z
    rest_scale: np.ndarray        # (J,)
    rest_matrix: np.ndarray       # (J, 4, 4)
    root_base: np.ndarray         # (J, 4, 4)
    hidden: np.ndarray            # bool (J,)
    end_site: np.ndarray          # bool (J,)
    rest_nonuniform: np.ndarray   # bool (J,): rest_matrix is not exactly a VQS

    @property
    def count(self) -> int:
        return len(self.names)

    def visible_indices(self) -> np.ndarray:
        return np.flatnonzero(~self.hidden)

    def visible_parent(self, joint: int) -> int:
        """Nearest ancestor that is not a hidden helper, or -1."""
        return topology.visible_parent(self.parents, self.hidden, joint)


@dataclass
class Track:
    """Keys of one joint and one kind: ``times`` seconds (K,), ``values`` (K, width).

    Translation width 3, rotation width 4 (w, x, y, z, unit), scale width 1
    (uniform).  Times are sorted ascending.  Before the first key and after
    the last the track holds that key.
    """

    times: np.ndarray
    values: np.ndarray

    @property
    def count(self) -> int:
        return len(self.times)


@dataclass
class TrackSet:
    """All tracks of one kind in a clip, packed: track ``k`` animates joint
    ``joints[k]`` with keys ``offsets[k]:offsets[k+1]`` of ``times``/``values``."""

    joints: np.ndarray    # int32 (T,)
    offsets: np.ndarray   # int64 (T + 1,)
    times: np.ndarray     # float64 (K,) seconds
    values: np.ndarray    # float64 (K, width)

    @classmethod
    def empty(cls, width: int) -> "TrackSet":
        return cls(np.zeros(0, np.int32), np.zeros(1, np.int64), np.zeros(0), np.zeros((0, width)))

    def track(self, joint: int) -> Track | None:
        hits = np.flatnonzero(self.joints == joint)
        if len(hits) == 0:
            return None
        a, b = self.offsets[hits[0]], self.offsets[hits[0] + 1]
        return Track(self.times[a:b], self.values[a:b])

    def counts(self) -> np.ndarray:
        return np.diff(self.offsets)


KINDS = ("translation", "rotation", "scale")


def key_ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenation of ``arange(s, s + n)`` for each (start, length) pair, vectorised."""
    heads = np.cumsum(lengths) - lengths
    return np.arange(int(np.sum(lengths))) + np.repeat(starts - heads, lengths)


@dataclass
class Clip:
    """One animation.  ``duration`` in seconds; playback time runs over
    [0, duration].  Joints with no track of a kind keep their rest value."""

    name: str
    duration: float                  # seconds
    ticks_per_second: float
    ticks_per_second_defaulted: bool  # the file said 0; DEFAULT_TICKS_PER_SECOND was used
    translation: TrackSet
    rotation: TrackSet
    scale: TrackSet
    # Morph target weights: track k drives morph slot ``weights.joints[k]``
    # (see :meth:`Model.morph_slots`), values (K, 1), linear between keys.
    weights: TrackSet = field(default_factory=lambda: TrackSet.empty(1))

    def tracks(self, kind: str) -> TrackSet:
        return getattr(self, kind)

    def animated_joints(self) -> np.ndarray:
        """Sorted joint indices with a track of any kind."""
        joints = np.concatenate([self.tracks(k).joints for k in KINDS]).astype(np.int64)
        return np.flatnonzero(np.bincount(joints)) if len(joints) else joints


@dataclass
class Mesh:
    """Triangles of one assimp mesh, in its node's space.

    ``bone_joints[b]`` is the skeleton joint of bone ``b``; ``offsets[b]``
    the bone's offset (inverse bind) matrix; the weights are packed as
    parallel arrays ``weight_vertex``, ``weight_bone``, ``weight_value``.
    ``node_joint`` is the joint the mesh's node moves with (the node itself
    or its nearest ancestor joint; -1 if none), ``node_offset`` the node's
    rest transform relative to that joint, and ``node_matrix`` the node's
    world transform at rest.

    Morph targets (blend shapes), T of them: ``morph_positions`` and
    ``morph_normals`` (T, V, 3) float32 are deltas from ``vertices`` and
    ``normals`` (zero where the file gives no target normals), applied
    before skinning as ``v + sum_t w_t * delta_t`` (relative morphing, as in
    glTF); ``morph_defaults`` (T,) the weights shown when no clip animates
    them; ``morph_names`` (T,) their names ("" when the file has none).
    """

    name: str
    vertices: np.ndarray        # float32 (V, 3)
    normals: np.ndarray         # float32 (V, 3) (zeros when absent)
    uvs: np.ndarray | None      # float32 (V, 2)
    faces: np.ndarray           # uint32 (F, 3)
    material_index: int
    node_name: str
    node_joint: int
    node_matrix: np.ndarray
    bone_joints: np.ndarray     # int32 (B,)
    offsets: np.ndarray         # float64 (B, 4, 4)
    weight_vertex: np.ndarray   # uint32 (W,)
    weight_bone: np.ndarray     # int32 (W,)
    weight_value: np.ndarray    # float32 (W,)
    node_offset: np.ndarray = field(default_factory=lambda: np.eye(4))  # node relative to node_joint
    morph_names: list[str] = field(default_factory=list)
    morph_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3), np.float32))
    morph_normals: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3), np.float32))
    morph_defaults: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))

    @property
    def morph_count(self) -> int:
        return len(self.morph_names)


@dataclass
class Material:
    """What the viewer draws a mesh with: diffuse colour (linear RGB, 0..1)
    and the diffuse texture's path (resolved next to the model file), if any."""

    name: str = ""
    diffuse: tuple = (0.72, 0.70, 0.66)
    texture: str | None = None


@dataclass(eq=False)        # compared and hashed by identity (derived data is keyed on it)
class Model:
    source: str                      # file name as given
    skeleton: Skeleton
    clips: list[Clip]
    meshes: list[Mesh]
    warnings: list[str] = field(default_factory=list)
    materials: list[Material] = field(default_factory=list)
    importer: str = ""               # the library that read it: "libassimp 6.0.5 (cmeel-assimp wheel: ...)"

    def morph_bases(self) -> np.ndarray:
        """(M + 1,) int64: mesh ``m``'s targets are morph slots
        ``bases[m]:bases[m + 1]`` (every morph target of the model, meshes in order)."""
        return np.concatenate([[0], np.cumsum([m.morph_count for m in self.meshes])]).astype(np.int64)

    @property
    def morph_count(self) -> int:
        """Morph slots of the model: the targets of all its meshes."""
        return sum(m.morph_count for m in self.meshes)

    def morph_slot_names(self) -> list[str]:
        """``mesh/target`` per morph slot (the target's index where it has no name)."""
        return [f"{mesh.name or 'mesh' + str(m)}/{name or t}" for m, mesh in enumerate(self.meshes)
                for t, name in enumerate(mesh.morph_names)]

    def morph_defaults(self) -> np.ndarray:
        """(S,) float64: every slot's default weight."""
        parts = [np.asarray(m.morph_defaults, np.float64) for m in self.meshes]
        return np.concatenate(parts) if parts else np.zeros(0)

    def find_clip(self, key: str | int | None, source: str | None = None) -> int:
        """Index of a clip by name or index (``None``: the first); -1 if none exist.

        An unknown clip raises ModelError naming ``source`` (default: the
        model's source) and listing the clips there are.
        """
        if key is None:
            return 0 if self.clips else -1
        if isinstance(key, str) and not key.lstrip("-").isdigit():
            for i, clip in enumerate(self.clips):
                if clip.name == key:
                    return i
        elif 0 <= int(key) < len(self.clips):
            return int(key)
        names = ", ".join(f"[{i}] {c.name}" for i, c in enumerate(self.clips)) or "none"
        raise ModelError(source or self.source, f"has no clip '{key}' (clips: {names})")
