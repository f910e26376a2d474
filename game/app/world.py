"""A world: an esper context, its packed pose store and its systems.

Each :class:`World` owns a uniquely named esper world, so several can exist
(tests give each its own).  ``spawn`` makes a character entity and one entity
per joint, then poses it once so the first frame is already correct.
"""
from __future__ import annotations

import itertools
import time

import esper
import numpy as np

from components.character.joint import Joint, Parent
from components.character.keyframes import Keyframes
from components.character.playback import Character, Playback
from components.character.transform import Transform, WorldTransform
from game.anim import posing
from game.anim.pose_store import PoseStore
from game.core.model import Model
from systems import stages
from systems.animation import animation, hierarchy

_names = itertools.count()


class World:
    """An esper world with the animation and hierarchy systems, and the
    scheduler of a step: systems run stage by stage (``systems.stages``),
    in the order they were added within a stage."""

    def __init__(self, name: str | None = None, reference: bool | None = None, dtype=np.float64,
                 crossfade: float = 0.0):
        """``reference``: None (default) the compiled kernels once they are
        ready, the numpy twins until then (game/anim/backend.py, asked every
        step, so a world made before the switch flips runs the kernels
        after); True always the plain numpy systems; False always the
        kernels (compiled on first use if numba's cache is empty); ``dtype`` is the pose precision (the viewer uses float32); ``crossfade``
        the seconds a clip switch blends over (0: cut; the viewer uses
        ``game.anim.crossfade.DEFAULT_SECONDS``)."""
        self.name = name or f"world-{next(_names)}"
        self.store = PoseStore(dtype, crossfade)
        self.reference = reference
        self.systems: list = []
        self.activate()
        self.add_system(animation.AnimationSystem(self.store, reference))
        self.add_system(hierarchy.HierarchySystem(self.store, reference))

    def add_system(self, processor) -> None:
        """Schedule a system in its declared ``STAGE`` (after those already there)."""
        if processor.STAGE not in stages.STEP_ORDER:
            raise ValueError(f"{type(processor).__name__}: unknown stage {processor.STAGE!r}")
        self.systems.append(processor)
        self.systems.sort(key=lambda system: stages.STEP_ORDER.index(system.STAGE))   # stable

    def system_order(self) -> list[str]:
        """Class names of the systems in the order one step runs them."""
        return [type(processor).__name__ for processor in self.systems]

    def activate(self) -> None:
        """Make this the current esper world."""
        esper.switch_world(self.name)

    def step(self, dt: float, timings: dict[str, float] | None = None) -> None:
        """Run every system once with ``dt`` seconds, in stage order.

        With ``timings``, each system's wall time (seconds) is added to
        ``timings[name]`` (the name without "System"), for the HUD.
        """
        self.activate()
        esper.clear_dead_entities()
        for processor in self.systems:
            if timings is None:
                processor.process(dt)
                continue
            start = time.perf_counter()
            processor.process(dt)
            name = type(processor).__name__.replace("System", "")
            timings[name] = timings.get(name, 0.0) + time.perf_counter() - start

    def spawn(self, model: Model, clip: int | None = None, seconds: float = 0.0,
              speed: float = 1.0, loop: bool = True, placement=None) -> int:
        """Add a character of ``model`` playing ``clip`` (default: first clip,
        or the rest pose when the model has none); return its entity.  It is
        posed at once, so the first frame is already right."""
        self.activate()
        group = self.store.group_for(model)
        if clip is None:
            clip = 0 if model.clips else group.library.clip_count
        slot = group.add(clip, seconds, speed, True, loop, placement)
        character = esper.create_entity(Playback(slot))
        skeleton = model.skeleton
        joints: list[int] = []
        for j, name in enumerate(skeleton.names):
            parent = int(skeleton.parents[j])
            joints.append(esper.create_entity(
                Joint(name, j, character, bool(skeleton.hidden[j]), bool(skeleton.end_site[j])),
                Transform(slot, j), WorldTransform(slot, j), Keyframes(model, j),
                Parent(joints[parent] if parent >= 0 else None)))
        esper.add_component(character, Character(slot, joints))
        posing.pose(group, slice(slot.row, slot.row + 1), self.reference)
        return character

    def despawn(self, character: int) -> None:
        """Remove a character and its joint entities."""
        self.activate()
        info = esper.component_for_entity(character, Character)
        info.slot.group.remove(info.slot)
        for entity in info.joints:
            esper.delete_entity(entity, immediate=True)
        esper.delete_entity(character, immediate=True)

    def close(self) -> None:
        """Delete the esper world."""
        if esper.current_world == self.name:
            esper.switch_world("default")
        esper.delete_world(self.name)
