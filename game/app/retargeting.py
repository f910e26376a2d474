"""``--retarget MOTION``: a motion's clip put onto the character, as one more clip.

The motion file is loaded like any model; its joints are mapped onto the
character's (:func:`game.analysis.bone_map.auto_map`, or a JSON bone map
given with ``--bone-map``: :func:`game.analysis.bone_map.load_map`), and its
clip is retargeted (:func:`game.anim.retarget.retarget_clip`: each mapped
bone's world rotation change from its rest, with the two rigs' rests
aligned; the hips' travel scaled by the leg lengths, heights measured from
each rig's floor in the clip, so a character given a BVH motion, whose
rest stands at the origin, walks on its floor).  The result is a new
Model: the character with the retargeted clip appended (named after the
source), so it plays, crossfades, exports and is printed like any clip.
No esper, no GL: the viewer runs this in its loading thread.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

from game.core.errors import ModelError
from game.core.model import Model


@dataclass(frozen=True)
class Request:
    """What to retarget onto the character: the motion file, its clip (name or
    index; None: the first) and a JSON bone map (None: the automatic one)."""

    motion: str
    motion_clip: object = None
    bone_map: str | None = None


@dataclass
class Retargeted:
    """The character with the new clip (``model``; the clip is
    ``model.clips[clip]``), the motion it came from and the bone map used."""

    model: Model
    clip: int
    motion: Model
    bone_map: object            # game.analysis.bone_map.BoneMap
    source_clip: int = 0        # the motion's clip that was retargeted

    def lines(self) -> list[str]:
        """What ``--info`` adds: the retargeted clip and the bone map's table."""
        clip = self.model.clips[self.clip]
        head = [f"retargeted: clip [{self.clip}] '{clip.name}' from {os.path.basename(self.motion.source)} "
                f"({clip.duration:.3f} s), {len(self.bone_map.pairs)} joints mapped"]
        return head + ["bone map:"] + ["  " + line for line in self.bone_map.table()]


def retarget(character: Model, motion_path: str, bone_map: str | None = None, motion_clip=None,
             in_place: bool = False) -> Retargeted:
    """Load ``motion_path`` and put its clip ``motion_clip`` (name or index;
    default its first) onto ``character``; ``bone_map``: a JSON bone map's
    path (default: the automatic one).  Raises ModelError naming the file
    when the motion has no clip or no joint of it maps onto the character."""
    from game.analysis import bone_map as bones
    from game.anim.retarget import retarget_clip
    from game.io.load import load_model
    motion = load_model(motion_path)
    motion.source = motion_path
    if not motion.clips:
        raise ModelError(motion_path, "has no animation to retarget")
    index = motion.find_clip(motion_clip, source=motion_path)
    mapping = bones.load_map(bone_map, character, motion) if bone_map else bones.auto_map(character, motion)
    if not mapping.pairs:
        raise ModelError(motion_path, f"no joint of it maps onto a joint of {os.path.basename(character.source)} "
                                      f"(it has {_some(motion)}; the character has {_some(character)})")
    names_t, names_s = first_visible(character.skeleton), first_visible(motion.skeleton)
    pairs = [(names_t[t], names_s[s]) for t, s in mapping.pairs.items()]
    clip = retarget_clip(character, motion, index, pairs, in_place=in_place, ground="clip")
    model = dataclasses.replace(character, clips=list(character.clips) + [clip])
    return Retargeted(model, len(model.clips) - 1, motion, mapping, index)


def first_visible(skeleton) -> dict[str, int]:
    """Joint name -> its first visible joint (a bone map's names mean those,
    as game.analysis.bone_map reads them; a repeated name's later joints and
    hidden helpers are not what it names)."""
    out: dict[str, int] = {}
    for joint in skeleton.visible_indices():
        out.setdefault(skeleton.names[int(joint)], int(joint))
    return out


def _some(model: Model) -> str:
    visible = model.skeleton.visible_indices()
    names = [model.skeleton.names[j] for j in visible[:5]]
    return ", ".join(names) + (", ..." if len(visible) > 5 else "") if names else "no joints"
