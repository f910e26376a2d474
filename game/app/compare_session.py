"""The viewer's A/B comparison: loading B, spawning it, its keys.

B is the file given by ``--compare B`` (shown from the start), as the
second file on the command line (``main.py A B``: shown on the
``compare.toggle`` key), or dropped on the window with Shift held (shown
at once).  It loads in the viewer's loading thread like any model (the
first measures too), then is spawned into the viewer's world as one more
character with a :class:`~components.character.follow.Follows` instead of
a Playback (playback keys and clip switches reach A only; the follow
system keeps B at A's clip time) and placed over or beside A
(``compare.mode``).  The measures and what the renderer reads are the
:class:`~game.ui.comparison.Comparing` in ``viewer.ui.comparing``.

A load of B that fails, or a B with no joint matching A's, is one error
line; A keeps playing and nothing else changes.  F5 (and any new A) keeps
B: it is spawned again and measured against the new A.
"""
from __future__ import annotations

import os

import esper
import numpy as np

from components.character.follow import Follows
from components.character.playback import Character, Playback
from game.anim import posing
from game.core.errors import ModelError
from game.ui import bindings, camera_math
from game.ui.comparison import Comparing, playback_clip

TOGGLE_KEYS = frozenset(bindings.keys_for("compare.toggle"))
MODE_KEYS = frozenset(bindings.keys_for("compare.mode"))
ALIGN_KEYS = frozenset(bindings.keys_for("compare.align"))
DROP_MODIFIER = "SHIFT"             # held while dropping a file: compare against it


class CompareSession:
    """The comparison of one :class:`~game.app.viewer.Viewer` (see the module doc)."""

    def __init__(self, viewer, prepare, path: str | None = None, shown: bool = False,
                 align: str = "none", clip_key=None, mode: str = "over", synchronous: bool = False):
        """``prepare(path)`` loads a model and makes it ready
        (game.app.viewer.prepare); ``path``: B's file (None: none yet);
        ``shown``: open it once A is shown; ``align``, ``clip_key`` (``--clip-b``) and ``mode`` as for
        :class:`~game.ui.comparison.Comparing`; ``synchronous``: B loads on
        the calling thread (offscreen), not in the viewer's loading thread."""
        self.viewer = viewer
        self.prepare = prepare
        self.synchronous = synchronous
        self.path = path
        self._given = (path, clip_key)        # the B and clip of the command line (a retarget's replace them)
        self._offered = None                  # (motion path, its bone map's pairs, its clip) of a retarget
        self.wanted = bool(shown and path)
        self.align, self.clip_key, self.mode = align, clip_key, mode
        self.prepared = None                  # B's game.app.viewer.Prepared, once loaded
        self.prepared_path = None             # ... of this file
        self.entity = None                    # B's character entity while shown
        self._future = None
        self.error: ModelError | None = None  # the last failure (a load of B, no joint matched)
        self.pairs: dict | None = None        # a retarget's bone map: B = its motion, matched so

    @property
    def comparing(self) -> Comparing | None:
        return self.viewer.ui.comparing

    # --- opening and closing
    def open(self, path: str) -> None:
        """Compare against ``path``: load it in the background (the current B stays until then)."""
        viewer = self.viewer
        self.path, self.wanted = path, True
        offered = self._offered
        if offered is not None and path == offered[0]:
            self.pairs, self.clip_key = offered[1], offered[2]
        elif self.pairs is not None:                  # another file: matched by name, its own clip
            self.pairs, self.clip_key = None, None
        if self._future is not None:
            self._future.cancel()
        viewer.status = f"loading {os.path.basename(path)} to compare ..."
        self._future = viewer._pool.submit(self.prepare, path)

    def load_now(self) -> None:
        """Load ``path`` on this thread and show it (offscreen: screenshot,
        record); a failure becomes ``viewer.error`` (they raise it)."""
        self.error = None
        try:
            self._loaded(self.prepare(self.path))
        except ModelError as exc:
            self._failed(exc)
        if self.error is not None:
            self.viewer.error = self.error

    def toggle(self) -> None:
        """The ``compare.toggle`` key: hide B, or show it (loading it the first time)."""
        viewer = self.viewer
        if self.comparing is not None:
            self.close()
            viewer.status = "comparison off"
        elif self.path is None:
            viewer.status = (f"nothing to compare with: give main.py A B, --compare B, or drop a "
                             f"file with {bindings.key_label(DROP_MODIFIER)} held")
        elif self.prepared is not None and self.prepared_path == self.path:
            self.wanted = True
            self._show()
        else:
            self.open(self.path)

    def close(self) -> None:
        """B leaves the world and the view (still loaded: the key shows it again)."""
        self.wanted = False
        self._despawn()
        self.viewer.ui.set_comparing(None)

    def offer_retarget(self, retargeted) -> None:
        """A motion was retargeted onto A (game.app.retargeting.Retargeted):
        unless another B was given, ``compare.toggle`` shows that motion
        beside A, joints matched by the bone map, playing its source clip."""
        motion = retargeted.motion.source
        self._offered = (motion, dict(retargeted.bone_map.pairs), retargeted.source_clip)
        if self.path is not None and self.pairs is None and self.path != motion:
            return                                      # another B was given: it stays
        fresh = self.path != motion or self.pairs is None
        self.path, self.pairs = motion, dict(retargeted.bone_map.pairs)
        self.clip_key = retargeted.source_clip
        if fresh and not self.wanted:
            self.mode = "beside"
        self.prepared = None

    def forget_retarget(self) -> None:
        """Another character is opened: a retarget's motion is B no more (the
        command line's B, if any, is again)."""
        if self._offered is None:
            return
        self._offered = None
        if self.pairs is not None:
            self.close()
            self.pairs, self.prepared = None, None
            self.path, self.clip_key = self._given

    # --- the viewer's calls
    def poll(self) -> None:
        """Main thread, every frame before the steps: a finished load of B; B's keys."""
        if self._future is not None and self._future.done():
            future, self._future = self._future, None
            try:
                self._loaded(future.result())
            except ModelError as exc:
                self._failed(exc)
            except Exception as exc:           # never let a bad B take the window down
                self._failed(ModelError(self.path, f"{type(exc).__name__}: {exc}"))
        viewer = self.viewer
        if viewer._take_keys(TOGGLE_KEYS):
            self.toggle()
        if self.comparing is None:
            viewer._take_keys(MODE_KEYS | ALIGN_KEYS)
            return
        if viewer._take_keys(MODE_KEYS):
            self.mode = self.comparing.toggle_mode()
            self._place()
        if viewer._take_keys(ALIGN_KEYS) and self._measured(self.comparing.cycle_align):
            self.align = self.comparing.align

    def follow_clip(self) -> None:
        """After the steps: A plays another clip than was measured, so B plays
        its match (posed at once), measured again."""
        comparing, playback = self.comparing, self.viewer.playback()
        if comparing is None or playback is None or self.entity is None:
            return
        model = self.viewer.model
        clip_a = playback_clip(model, playback.clip)
        if not comparing.stale(model, clip_a):
            return
        if self._measured(lambda: comparing.rebuild(model, clip_a)) is None:
            return
        slot = comparing.slot_b
        group, row = slot.group, slot.row
        group.clip[row] = _playback_index(comparing)
        group.seconds[row] = min(playback.seconds, float(group.library.durations[group.clip[row]]))
        posing.pose(group, slice(row, row + 1), self.viewer.world.reference)   # shown so at once

    def detach(self) -> None:
        """Before A's characters are replaced (the store is cleared): B's
        entity and its measures go (:meth:`attach` shows B again, measured
        against the new A, when it is wanted)."""
        self._despawn()
        self.viewer.ui.set_comparing(None)

    def attach(self) -> None:
        """After A is shown: B again when it is wanted (loading it first when it is not yet)."""
        if not self.wanted:
            return
        if self.prepared is not None and self.prepared_path == self.path:
            self._show()
        elif self.synchronous:
            self.load_now()
        elif self._future is None:
            self.open(self.path)

    # --- inside
    def _loaded(self, prepared) -> None:
        prepared.model.source = self.path
        self.prepared, self.prepared_path = prepared, self.path
        if self.wanted:
            self._show()

    def _failed(self, error: ModelError) -> None:
        self.wanted = False
        self.error = error
        self.viewer.show_error(f"{error} (not compared)")

    def _show(self) -> None:
        """Spawn B (again), measured against the A shown now."""
        viewer = self.viewer
        playback = viewer.playback()
        if playback is None:
            return                                   # A is not shown yet: attach() will
        self._despawn()
        prepared = self.prepared
        comparing = Comparing(prepared.model, prepared.bounds, self.clip_key, self.align, self.mode,
                              pairs=self.pairs)
        model = viewer.model
        if self._measured(lambda: comparing.rebuild(model, playback_clip(model, playback.clip)),
                          comparing) is None:
            self.wanted = False
            viewer.ui.set_comparing(None)             # nothing stale of an earlier B or A stays
            return
        world = viewer.world
        self.entity = world.spawn(prepared.model, _playback_index(comparing))
        world.activate()
        esper.remove_component(self.entity, Playback)
        esper.add_component(self.entity, Follows(playback.slot))
        comparing.slot_b = esper.component_for_entity(self.entity, Character).slot
        viewer.ui.set_comparing(comparing)
        self._place()
        if viewer.status.startswith("loading"):
            viewer.status = ""
        if viewer.on_report is not None:
            viewer.on_report(f"comparing {os.path.basename(viewer.path)} with {os.path.basename(self.path)}: "
                             f"{comparing.summary()}")

    def _measured(self, measure, comparing: Comparing | None = None):
        """``measure()``, or None after showing its ModelError (no joint matched: B closes)."""
        try:
            return measure() or True
        except ModelError as exc:
            self.error = exc
            self.viewer.show_error(f"{exc} (not compared)")
            if comparing is None:
                self.close()
            return None

    def _place(self) -> None:
        """B's placement for the mode; the camera frames A and B."""
        comparing, viewer = self.comparing, self.viewer
        low, high = (np.asarray(v, np.float64) for v in viewer._prepared.bounds)
        placement = comparing.placement((low, high), camera_math.right_of_yaw(viewer.camera.frame_yaw))
        slot = comparing.slot_b
        slot.group.placement[slot.row] = placement
        b_low, b_high = (np.asarray(v, np.float64) * comparing.scale + placement[:3, 3]
                         for v in comparing.bounds_b)
        camera_math.frame_bounds(viewer.camera, np.minimum(low, b_low), np.maximum(high, b_high),
                                 viewer.camera_system.aspect)

    def _despawn(self) -> None:
        if self.entity is not None:
            self.viewer.world.despawn(self.entity)
            self.entity = None


def _playback_index(comparing: Comparing) -> int:
    """B's clip as its group's clip index (its rest pose: the library's clip count)."""
    return comparing.clip_b if comparing.clip_b >= 0 else len(comparing.model_b.clips)
