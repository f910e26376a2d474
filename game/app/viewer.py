"""The running viewer, without the window: world, input, camera, systems,
loading, fixed steps and the HUD text (laid out by game/ui/hud.py).  The
window (game/app/window.py) and the offscreen screenshot
(game/app/screenshot.py) both drive one of these.

Per frame: ``tick(elapsed)`` runs 0..max_steps fixed steps of ``STEP``
seconds (the systems stage by stage: input (the UI's keys, clicks and
camera points) -> control (camera, overlays, playback) -> animate ->
propagate -> after propagation (root motion, the first character's ghosts),
each timed for the HUD); then
the window's RenderSystem draws.  Input is recorded by event handlers into
``self.input`` only.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
import os
from dataclasses import dataclass

import esper
import numpy as np

from components.character.playback import Playback
from components.view.camera import Camera
from components.view.input_state import InputState
from components.view.overlays import Overlays
from game.anim import backend, warm
from game.anim.clip_library import ClipLibrary
from game.anim.crossfade import DEFAULT_SECONDS as CROSSFADE_SECONDS
from game.app import startup_trace
from game.app.compare_session import CompareSession
from game.app.frame_clock import FixedStepper
from game.app.jobs import Jobs
from game.app.retargeting import first_visible
from game.app.working_state import WorkingState
from game.app.world import World
from game.core.errors import ModelError, ViewerError
from game.core.model import Model
from game.ui import bindings, camera_math, hud
from game.ui.viewer_ui import ModelUi, UiContext, ViewerUi
from systems.animation import follow, root_motion
from systems.animation import ghosts as ghost_system
from systems.control import camera_control, overlay_control, playback_control, ui_input

STEP = 1.0 / 120.0
# the keys read per frame by _open_requested (game/ui/bindings.py)
RELOAD_KEYS = frozenset(bindings.keys_for("app.reload"))
CROWD_ADD_KEYS = frozenset(bindings.keys_for("app.crowd_add"))
CROWD_REMOVE_KEYS = frozenset(bindings.keys_for("app.crowd_remove"))
RECORD_KEYS = frozenset(bindings.keys_for("app.record"))
EXPORT_KEYS = frozenset(bindings.keys_for("app.export"))
DISMISS_KEYS = frozenset(bindings.keys_for("app.dismiss"))
RETARGET_KEYS = frozenset(bindings.keys_for("retarget.second"))     # read by tick: the error goes


@dataclass
class Prepared:
    """A model loaded and made ready off the main thread."""

    model: Model
    library: ClipLibrary
    clip: int
    bounds: tuple
    ui: ModelUi
    frame_yaw: float        # radians: the start view's yaw (the skeleton's front, a little round)
    retargeted: object = None       # game.app.retargeting.Retargeted when a motion was put on it
    retarget_error: ModelError | None = None    # ... or why it could not be (the character shows anyway)


# how the compiled kernels come (Viewer's ``kernels``): always (compiled on
# first use), in the background (numpy until ready), or before the first frame
KERNEL_MODES = ("compiled", "background", "wait")


def window_kernels(env=None) -> str:
    """The window's kernel mode: ``VIEWER_KERNELS`` ("background", the
    default, or "wait": the old start, the model shown once the kernels are
    compiled); another value raises ViewerError naming the variable."""
    value = (os.environ if env is None else env).get("VIEWER_KERNELS", "") or "background"
    if value not in KERNEL_MODES[1:]:
        raise ViewerError("VIEWER_KERNELS", f"'{value}' is not one of: background, wait")
    return value


def prepare(path: str, clip_key=None, wait_kernels: bool = False, retarget=None) -> Prepared:
    """Load, pack the clips, measure the bounds and the start view's yaw
    from one sampling of the clip (thread-safe: no esper); ``wait_kernels``:
    first make the compiled kernels ready (compiling them when numba's cache
    is empty: tens of seconds); ``retarget`` (a game.app.retargeting.Request):
    put that motion on the model as one more clip, the one shown unless
    ``clip_key`` names another (when it fails, the model comes without it
    and ``retarget_error`` says why)."""
    from game.analysis.framing import sample_positions, skeleton_bounds
    from game.io.load import load_model
    if wait_kernels:
        warm.load()
    model = load_model(path)
    retargeted = problem = None
    if retarget is not None:
        from game.app import retargeting
        model.source = path
        try:
            retargeted = retargeting.retarget(model, retarget.motion, retarget.bone_map, retarget.motion_clip)
            model = retargeted.model
        except ModelError as exc:
            problem = exc.with_traceback(None)
        except Exception as exc:             # the character shows anyway: one line on the motion
            problem = ModelError(retarget.motion, f"cannot retarget it: {type(exc).__name__}: {exc}")
    clip = model.find_clip(clip_key, source=path)
    if retargeted is not None and clip_key is None:
        clip = retargeted.clip
    library = ClipLibrary.for_model(model)
    clip = clip if clip >= 0 else library.clip_count
    positions = sample_positions(model, library, clip)        # evenly over the clip, from 0 s
    ui = ModelUi(model, library)
    return Prepared(model, library, clip, skeleton_bounds(model, library, clip, positions), ui,
                    _start_yaw(model, ui, positions[0]), retargeted, problem)


def _start_yaw(model: Model, ui: ModelUi, positions: np.ndarray) -> float:
    """The yaw the camera frames the model from: its skeleton's front in the
    pose ``positions`` (J, 3) (the clip's first), a little round
    (game/ui/camera_math.py)."""
    tree, names = ui.tree, model.skeleton.names                 # the visible joints
    parents = [tree.position.get(tree.parent[int(j)], -1) for j in tree.visible]
    facing = camera_math.skeleton_facing(positions[tree.visible], [names[j] for j in tree.visible], parents)
    return camera_math.start_yaw(facing)


def ghosts_line(settings) -> str:
    """The HUD's line while the ghosts are on: ``"ghosts 3+3 every 5 frames
    (Ctrl+G off; ...)"``, their settings (game.anim.ghosts.GhostSettings)
    and the keys that change them."""
    label = bindings.label
    return (f"{settings.text()}   ({label('ghosts.toggle')} off; "
            f"{label('ghosts.fewer', 'ghosts.more')} fewer / more; "
            f"{label('ghosts.step_down', 'ghosts.step_up')} step; {label('ghosts.unit')} frames / s)")


def compare_lines(comparing, seconds: float) -> list[str]:
    """The HUD's lines while comparing (game.ui.comparison.Comparing.hud_lines),
    the second with the keys (``compare.toggle`` off, mode, alignment)."""
    label = bindings.label
    lines = comparing.hud_lines(seconds)
    lines[-1] += (f"   ({label('compare.toggle')} off; {label('compare.mode')} over / beside; "
                  f"{label('compare.align')} align)")
    return lines


class Viewer:
    def __init__(self, path: str, clip_key=None, synchronous: bool = False, crowd: int = 1,
                 crossfade: float = CROSSFADE_SECONDS, select: str | None = None,
                 kernels: str = "compiled", inspector: bool = False, ghosts: bool = False,
                 curves: bool = False, compare: str | None = None, second: str | None = None,
                 align: str = "none", clip_b=None, beside: bool = False, retarget=None):
        """``select``: a joint name to select (with inspector and trail) once loaded;
        ``inspector``: show the inspector panel once loaded (the selected
        joint's, or a model without joints' morph weights); ``ghosts``: the
        first character's ghosts (onion skin) shown from the start; ``curves``:
        the curve view shown once loaded; ``compare``: model B compared with
        A (shown once A is), or ``second``: B known but shown on the
        ``compare.toggle`` key; ``align``, ``clip_b`` (a clip name or
        index of B) and ``beside`` (B beside A, not over it) as for
        ``--compare`` (game/app/compare_session.py); ``retarget`` (a
        game.app.retargeting.Request): that motion put on the model, shown
        (F5 keeps it; a file dropped with Ctrl held replaces it).
        ``kernels`` (KERNEL_MODES): "compiled" the characters always run the
        compiled kernels; "background" the numpy twins until the kernels,
        compiled in a child process from the first model shown on, are
        ready (the window); "wait" the model is shown once they are ready."""
        if kernels not in KERNEL_MODES:
            raise ValueError(f"kernels: {kernels!r} is not one of {', '.join(KERNEL_MODES)}")
        self.kernels = kernels
        self._trace = startup_trace.StartupTrace() if startup_trace.enabled() else None
        self.path = path
        self._select = select
        self.retarget = retarget
        self._prepared = None                # the Prepared shown (its bounds, its retarget)
        self.jobs = Jobs()                   # the record and export keys' background processes
        self.viewport = (1280, 720)          # the window's size (set_viewport): the recordings' size
        self._inspector = inspector
        self._curves = curves
        self.crowd_size = max(1, int(crowd))
        self.crowd: list[int] = []           # characters beyond the first
        # float32 poses: half the memory traffic
        self.world = World(reference=False if kernels == "compiled" else None, dtype=np.float32,
                           crossfade=max(float(crossfade), 0.0))
        self.input = InputState()
        self.overlays = Overlays()
        self.camera = Camera()
        self.ui = ViewerUi(UiContext(
            playback=self.playback, model=lambda: self.model, overlays=self.overlays,
            camera=self.camera, store=self.world.store,
            play_clip=lambda clip: playback_control.play_clip(clip, self.world.name)))
        self.timings: dict[str, float] = {}
        self.frame_timings: dict[str, float] = {}
        self.world.activate()
        esper.create_entity(self.camera, self.input, self.overlays)
        self._add_systems()
        if ghosts:
            self.world.store.ghosts.settings = dataclasses.replace(self.world.store.ghosts.settings,
                                                                   shown=True)
        self.stepper = FixedStepper(step=STEP)
        self.character = None
        self.library = None
        self.model = None
        self.fps = 0.0
        self.render_ms = 0.0
        self.status = ""
        self.error = None
        self.on_error = None     # called with each error line as it is shown (the window: stderr)
        self.on_report = None    # called with the comparison's matching line (the window: stdout)
        self.second = second                 # main.py A B: B, to compare with or retarget
        self.compare = CompareSession(self, prepare, compare or second, shown=compare is not None,
                                      align=align, clip_key=clip_b,
                                      mode="beside" if beside else "over", synchronous=synchronous)
        self._future = None
        self._loading_path = None
        self._keep_state = False             # the load under way is F5's: keep the working state
        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
        if synchronous:
            self._install(prepare(path, clip_key, kernels == "wait", retarget))      # B too (compare)
        else:
            self.open(path, clip_key)

    def open(self, path: str, clip_key=None) -> None:
        """Start loading ``path`` in the background; the current model keeps
        playing until it is ready (and stays if the load fails)."""
        if self._future is not None:
            self._future.cancel()
        self._loading_path = path
        self.status = f"loading {os.path.basename(path)} ..."
        if self.retarget is not None:
            self.status = (f"loading {os.path.basename(path)} and retargeting "
                           f"{os.path.basename(self.retarget.motion)} onto it ...")
        self._future = self._pool.submit(prepare, path, clip_key, self.kernels == "wait", self.retarget)
        self._keep_state = False

    def reload(self) -> None:
        """Load the current file again (F5), keeping the working state that
        still applies to it (game/app/working_state.py: clip and joint by
        name, time, speed, pause, loop, inspector, trail, camera; the crowd
        size and the overlays stay anyway), taken when the new one is ready."""
        self.open(self.path)
        self._keep_state = True

    def _add_systems(self) -> None:
        self.world.add_system(ui_input.UiInputSystem(self.ui, self.input, self.camera))
        self.camera_system = camera_control.CameraControlSystem()
        self.world.add_system(self.camera_system)
        self.world.add_system(overlay_control.OverlayControlSystem())
        self.world.add_system(playback_control.PlaybackControlSystem(self.input))
        self.world.add_system(root_motion.RootMotionSystem(self.world.store, self.input))
        self.ghost_system = ghost_system.GhostSystem(self.world.store, self.input, self._first_slot,
                                                     self.world.reference)
        self.world.add_system(self.ghost_system)
        self.world.add_system(follow.FollowSystem(self.world.reference))

    def _first_slot(self):
        """The first character's pose-store slot (the ghosts'), None before a model is shown."""
        playback = self.playback()
        return None if playback is None else playback.slot

    def _install(self, prepared: Prepared) -> None:
        """Show ``prepared``: replaces the characters, frames the start view
        (``prepared.frame_yaw``); after F5 the kept working state comes back."""
        self.world.activate()
        kept = None
        if self.character is not None:
            if self._keep_state:
                kept = WorkingState.capture(self)
            self.compare.detach()
            for entity in [self.character] + self.crowd:
                self.world.despawn(entity)
            self.world.store.groups.clear()
            self.character, self.crowd = None, []
        self._keep_state = False
        self.model, self.library = prepared.model, prepared.library
        self._prepared = prepared
        clip, seconds = (prepared.clip, 0.0) if kept is None else \
            kept.spawn_args(prepared.model, prepared.library, prepared.clip)
        self.character = self.world.spawn(prepared.model, clip, seconds=seconds)
        self.ui.install(prepared.ui)
        self.camera.frame_yaw = prepared.frame_yaw
        self.resize_crowd(self.crowd_size)
        if kept is not None:
            kept.restore(self, [self.character] + self.crowd)
        self.status = ""
        self._retarget_shown(prepared)
        if self.kernels == "background":     # from the first model shown on (no-op after)
            warm.start_background()
        if self._select:                     # --select: for the model it was given with
            self.select_joint(self._select)
            self._select = None
        if self._inspector:                  # --inspector: likewise, once
            self.ui.inspector_shown = True
            self._inspector = False
        if self._curves:                     # --curves: likewise, once
            self.ui.curve_view.shown = True
            self._curves = False
        self.compare.attach()

    def retarget_motion(self, path: str | None) -> None:
        """Put the motion ``path`` (None: the second file of the command line)
        onto the model shown: it loads again with the retargeted clip, in the
        background (the model keeps playing meanwhile)."""
        from game.app.retargeting import Request
        if path is None and self.retarget is not None:
            self.open(self.path)                 # the same request again: its clip and bone map kept
            return
        path = path or self.second
        if path is None:
            self.status = ("nothing to retarget: give main.py CHARACTER MOTION, --retarget MOTION, "
                           "or drop a motion file with Ctrl held")
            return
        self.retarget = Request(path)
        self.open(self.path)

    def _retarget_shown(self, prepared: Prepared) -> None:
        """The retarget's outcome: its error line (the character shows
        without it), or its mapping offered to the comparison (the source
        beside the character on ``compare.toggle``) and reported."""
        if prepared.retarget_error is not None:
            self.error = prepared.retarget_error
            self.show_error(f"{prepared.retarget_error} (not retargeted)")
            return
        done = prepared.retargeted
        if done is None:
            return
        names = first_visible(done.model.skeleton)
        self.ui.retarget_marks = (done.clip, np.array([names[n] for n in done.bone_map.unmapped_target
                                                       if n in names], np.int64))
        self.compare.offer_retarget(done)
        if self.on_report is not None:
            for line in done.lines():
                self.on_report(line)

    def resize_crowd(self, count: int) -> None:
        """Have ``count`` characters of the model on a square grid, each with
        its own phase and a slightly different speed; frame them all."""
        count = max(1, min(int(count), 100_000))
        prepared = self._prepared
        low, high = prepared.bounds
        spacing = 1.3 * float(max(high[0] - low[0], high[2] - low[2], 1e-3))
        side = int(np.ceil(np.sqrt(count)))
        while len(self.crowd) + 1 > count:
            self.world.despawn(self.crowd.pop())
        clip = self.playback().clip          # newcomers play what the first character plays
        duration = float(self.library.durations[clip])
        for k in range(len(self.crowd) + 1, count):
            placement = np.eye(4)
            placement[0, 3], placement[2, 3] = (k % side) * spacing, (k // side) * spacing
            phase = (k * 0.6180339887) % 1.0 * duration
            speed = 1.0 + 0.15 * (((k * 0.7548776662) % 1.0) * 2.0 - 1.0)
            self.crowd.append(self.world.spawn(prepared.model, clip, seconds=phase,
                                               speed=speed, placement=placement))
        self.crowd_size = count
        rows = (count - 1) // side
        extent = np.array([(min(count, side) - 1) * spacing, 0.0, rows * spacing])
        camera_math.frame_bounds(self.camera, low, high + extent, self.camera_system.aspect)

    def set_viewport(self, width: int, height: int) -> None:
        """The window's size changed (window pixels): F (and the first
        framing) fit this aspect; panning scales with this height."""
        self.camera_system.set_viewport(width, height)
        self.viewport = (int(width), int(height))

    # --- the record key: the clip to a video next to the model, in the background
    def record_clip(self) -> str | None:
        """Record the first character's clip as the window shows it (its size,
        crowd, selection, inspector, ghosts, curve view) to an MP4 next to the
        model, in a background process (``main.py --record``: the window keeps
        playing); the status line says where, and when it is done.  Returns
        the output path, None when there is nothing to record or one runs."""
        playback = self.playback()
        if playback is None or self.jobs.busy("recording"):
            return None
        from game.app import record_paths as record
        model = self.model
        clip_name = model.clips[playback.clip].name if not playback.rest and model.clips else None
        out = record.output_next_to(self.path, clip_name)
        width, height = (max(2, v - v % 2) for v in self.viewport)
        joint = self.ui.selected_joint()
        command = record.window_command(
            self.path, out, playback.clip if not playback.rest else 0, (width, height),
            crowd=self.crowd_size, inspector=self.ui.inspector_shown,
            select=model.skeleton.names[joint] if self.ui.user_selected and joint >= 0 else None)
        command += ["--ghosts"] * self.world.store.ghosts.settings.shown
        command += ["--curves"] * self.ui.curve_view.shown
        comparing = self.ui.comparing
        if comparing is not None:
            command += ["--compare", self.compare.path, "--align", comparing.align]
            command += ["--clip-b", str(comparing.clip_b)] if comparing.clip_b >= 0 else []
            command += ["--beside"] * (comparing.mode == "beside")
        command += self._retarget_arguments()
        return self._start_job("recording", command, out, "recorded {out}")

    def export_model(self) -> str | None:
        """Export the model shown (every clip) as a GLB next to it, in a
        background process (``main.py --export``); the status line says
        where, and what was written when it is done.  Returns the output
        path, None when there is nothing to export or one runs."""
        if self.model is None or self.jobs.busy("export"):
            return None
        from game.app import record_paths
        out = record_paths.output_next_to(self.path, ext=".glb")
        command = record_paths.export_command(self.path, out) + self._retarget_arguments()
        return self._start_job("export", command, out, "{stdout}")

    def _retarget_arguments(self) -> list[str]:
        """The command-line options of the retarget shown (none without one)."""
        request = self.retarget
        if request is None or self._prepared is None or self._prepared.retargeted is None:
            return []
        out = ["--retarget", request.motion]
        out += ["--retarget-clip", str(request.motion_clip)] if request.motion_clip is not None else []
        return out + (["--bone-map", request.bone_map] if request.bone_map else [])

    def _start_job(self, kind: str, command: list[str], out: str, done: str) -> str | None:
        try:
            self.jobs.start(kind, command, out, done)
        except OSError as exc:
            self.show_error(f"{out}: cannot start the {kind} ({exc})")
            return None
        verb = "recording" if kind == "recording" else "exporting"
        self.status = f"{verb} {os.path.basename(out)} in the background ..."
        return out

    def _poll_jobs(self) -> None:
        """Background jobs that ended: what they wrote, or their one-line error."""
        for ok, line in self.jobs.finished():
            if ok:
                self.status = line
            else:
                self.show_error(line)

    def select_joint(self, name: str) -> None:
        """Select the visible joint called ``name`` (its inspector and trail
        shown), or report that it does not exist."""
        skeleton = self.model.skeleton
        visible = [skeleton.names[j] for j in skeleton.visible_indices()]
        if name not in visible:
            self.error = ModelError(self.path, f"no joint named {name!r} to select")
            self.show_error(str(self.error))
            return
        self.overlays.selected = visible.index(name)
        self.ui.user_selected = self.ui.inspector_shown = self.ui.trail_shown = True

    # --- the timeline and clip list take left presses first (game/app/window.py asks)
    def ui_press(self, x: float, y: float, button: str = "LEFT") -> bool:
        """A press at framebuffer pixel (x, y): True when the UI takes it."""
        self.world.activate()
        return self.ui.press(x, y, button)

    def ui_wheel(self, x: float, y: float, notches: float) -> bool:
        """The wheel over (x, y): True when the UI (the curve view) takes it."""
        self.world.activate()
        return self.ui.wheel(x, y, notches)

    def ui_drag(self, x: float, y: float) -> None:
        self.world.activate()
        self.ui.drag(x, y)

    def ui_release(self, x: float, y: float) -> None:
        self.world.activate()
        self.ui.release(x, y)

    def poll_loading(self) -> None:
        """Install the model when the loading thread is done (main thread)."""
        if self._future is None or not self._future.done():
            return
        future, self._future = self._future, None
        path, self._loading_path = self._loading_path, None
        try:
            prepared = future.result()
            self.error = None
            self._install(prepared)
            self.path = path
        except ModelError as exc:
            self._failed(exc)
        except Exception as exc:          # never let a bad file take the window down
            self._failed(ModelError(path, f"{type(exc).__name__}: {exc}"))

    def _open_requested(self) -> None:
        """Files dropped on the window, and F5, recorded by the event handlers."""
        if self.input.dropped:
            path = self.input.dropped[-1]
            self.input.dropped.clear()
            self.retarget = None                 # a new character: the retarget was the old one's
            self.compare.forget_retarget()
            self.open(path)
        if self.input.compare_dropped:
            path = self.input.compare_dropped[-1]
            self.input.compare_dropped.clear()
            self.compare.open(path)
        if self.input.retarget_dropped:
            path = self.input.retarget_dropped[-1]
            self.input.retarget_dropped.clear()
            self.retarget_motion(path)
        if self._take_keys(RETARGET_KEYS):
            self.retarget_motion(None)
        self.compare.poll()
        if self._take_keys(RELOAD_KEYS):
            self.reload()
        if self._take_keys(RECORD_KEYS):
            self.record_clip()
        if self._take_keys(EXPORT_KEYS):
            self.export_model()
        self._poll_jobs()
        if self.character is not None:
            change = bindings.CROWD_STEP * (sum(k in CROWD_ADD_KEYS for k in self.input.pressed)
                                            - sum(k in CROWD_REMOVE_KEYS for k in self.input.pressed))
            if change:
                self.resize_crowd(self.crowd_size + change)

    def show_error(self, line: str) -> None:
        """Show ``"error: <line>"`` in the window until it is dismissed (the
        ``app.dismiss`` key) or replaced by the next status; ``on_error``
        (when set) gets ``line`` at once."""
        self.status = f"error: {line}"
        if self.on_error is not None:
            self.on_error(line)

    def _dismiss_requested(self) -> None:
        """The dismiss key (consumed here): an error message goes; other status stays."""
        if self._take_keys(DISMISS_KEYS) and self.status.startswith("error"):
            self.status = ""

    def _take_keys(self, keys: frozenset) -> bool:
        """Take every press of ``keys`` out of the step's presses; True when there was one."""
        pressed = self.input.pressed
        if not any(k in keys for k in pressed):
            return False
        pressed[:] = [k for k in pressed if k not in keys]
        return True

    def _failed(self, error: ModelError) -> None:
        """Show a failed load; the model already shown (if any) keeps playing.
        ``error`` is kept without its traceback (no frames held alive)."""
        self.error = error.with_traceback(None)
        keep = " (still showing the previous model)" if self.character is not None else ""
        self.show_error(f"{error}{keep}")

    def tick(self, elapsed: float) -> int:
        """Advance wall-clock ``elapsed`` seconds: run the fixed steps due now."""
        self._dismiss_requested()
        self.poll_loading()
        self._open_requested()
        if np.isfinite(elapsed) and elapsed > 0:
            self.fps = 0.9 * self.fps + 0.1 / elapsed if self.fps else 1.0 / elapsed
        steps = self.stepper.advance(elapsed)
        self.timings.clear()
        for k in range(steps):
            self.world.step(STEP, self.timings)
            if k == 0:
                self.input.end_step()
        if steps:
            self.frame_timings = dict(self.timings)
            self.compare.follow_clip()           # A switched clips in these steps: B follows
        return steps

    def step_once(self, dt: float = 0.0) -> None:
        """Run every system once with ``dt`` (offscreen rendering, tests)."""
        self.world.step(dt)
        self.input.end_step()
        self.compare.follow_clip()

    def playback(self) -> Playback | None:
        if self.character is None:
            return None
        self.world.activate()
        return esper.component_for_entity(self.character, Playback)

    def hud_text(self) -> str:
        """The HUD's text now (game/ui/hud.py makes it from these values)."""
        playback = self.playback()
        joint = self.ui.selected_joint() if playback is not None else -1
        store = self.world.store
        kernels = backend.note()
        text = hud.hud_text(
            fps=self.fps, file=os.path.basename(self.path) if playback is not None else None,
            playback=playback, model=self.model, library=self.library,
            crowd_size=self.crowd_size, camera_mode=self.camera.mode,
            crossfade=store.crossfade, in_place=store.in_place,
            selected=self.model.skeleton.names[joint] if joint >= 0 else None,
            weights=self.overlays.weights, notice=self.overlays.notice, kernels=kernels)
        if playback is None:
            return text
        extra = [ghosts_line(store.ghosts.settings)] if store.ghosts.settings.shown else []
        if self.ui.comparing is not None:
            extra += compare_lines(self.ui.comparing, playback.seconds)
        if not extra:
            return text
        lines = text.split("\n")       # after the modes (before notice, kernels, keys)
        at = len(lines) - 1 - bool(self.overlays.notice) - bool(kernels)
        return "\n".join(lines[:at] + extra + lines[at:])

    def profile_text(self) -> str:
        """The profiling overlay's text ("" while it is off, F3): the last
        frame's milliseconds per system and of the last draw."""
        if not self.overlays.profile:
            return ""
        return hud.profile_text(self.frame_timings, self.render_ms)

    def frame_drawn(self) -> None:
        """The window drew a frame (VIEWER_STARTUP_TRACE: game/app/startup_trace.py)."""
        if self._trace is not None:
            self._trace.frame(self.playback(), backend.ready())

    def close(self) -> None:
        if self.kernels == "background":
            warm.stop()
        if self._future is not None:
            self._future.cancel()
        self._pool.shutdown(wait=False, cancel_futures=True)
        self.world.close()

