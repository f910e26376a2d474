"""The lines pass: floor grid and world axes, each joint's local axes, and
the selected joint's motion trail, all world space, with the coloured-lines
program (the skeleton pass draws its bones with the same program).

:func:`grid_lines` and :func:`axis_segments` are plain numpy (no GL);
:class:`LinesPass` keeps the line buffers.  GL through
:mod:`systems.render.gl_draw`.
"""
from __future__ import annotations

import numpy as np

from components.view.camera import Camera
from systems.render import gl_draw

GRID_MINOR = (0.30, 0.32, 0.37, 1.0)     # RGBA 0..1
GRID_MAJOR = (0.46, 0.48, 0.55, 1.0)     # every fifth line
AXIS_COLORS = np.array([[0.95, 0.25, 0.25, 1.0], [0.30, 0.90, 0.35, 1.0], [0.30, 0.50, 1.0, 1.0]])  # x y z
TRAIL_PAST = (0.95, 0.55, 0.25)          # RGB 0..1: where the joint was (and the past ghosts)
TRAIL_FUTURE = (0.35, 0.85, 1.0)         # where it will be (and the future ghosts: systems/render/ghosts.py)
AXES_WIDTH = 2.0                         # framebuffer pixels
TRAIL_WIDTH = 3.0


def nice_step(length: float) -> float:
    """1, 2 or 5 times a power of ten, near ``length``."""
    power = 10.0 ** np.floor(np.log10(max(length, 1e-12)))
    for factor in (1.0, 2.0, 5.0, 10.0):
        if factor * power >= length:
            return factor * power
    return 10.0 * power


def grid_lines(low: np.ndarray, high: np.ndarray):
    """Floor grid under the box [low, high] (world space, at its lowest y) and
    world axes at the origin: ``(points (2n, 3), colors (2n, 4), step)``,
    ``step`` the grid's spacing in world units."""
    size = float(max(high[0] - low[0], high[2] - low[2], high[1] - low[1], 1e-3))
    step = nice_step(size / 10.0)
    half = np.ceil(1.2 * size / step) * step
    cx = np.round((low[0] + high[0]) / 2 / step) * step
    cz = np.round((low[2] + high[2]) / 2 / step) * step
    y = float(low[1])
    points, colors = [], []
    for k, offset in enumerate(np.arange(-half, half + step / 2, step)):
        color = GRID_MAJOR if int(round(offset / step)) % 5 == 0 else GRID_MINOR
        points += [[cx + offset, y, cz - half], [cx + offset, y, cz + half],
                   [cx - half, y, cz + offset], [cx + half, y, cz + offset]]
        colors += [color] * 4
    axis_length = 2 * step
    for axis in range(3):
        tip = np.zeros(3)
        tip[axis] = axis_length
        points += [[0, 0, 0], tip.tolist()]
        colors += [AXIS_COLORS[axis]] * 2
    return np.array(points), np.array(colors), step


def axis_segments(world: np.ndarray, centers: np.ndarray, length: float) -> np.ndarray:
    """(n * Jv * 6, 3): for each joint (``world`` (n, Jv, 4, 4), ``centers``
    its translations), segments of ``length`` world units along its local x, y, z."""
    basis = world[..., :3, :3]
    basis = basis / np.maximum(np.linalg.norm(basis, axis=-2, keepdims=True), 1e-12)
    tips = centers[..., None, :] + length * np.swapaxes(basis, -1, -2)     # (n, Jv, 3 axes, 3)
    starts = np.broadcast_to(centers[..., None, :], tips.shape)
    return np.stack([starts, tips], axis=-2).reshape(-1, 3)


def joint_axis_segments(joints: list) -> np.ndarray:
    """Every joint's axes, three cube edges long: ``joints`` is
    :attr:`systems.render.skeleton.SkeletonFrame.joints` ((world, cube edge) per group)."""
    parts = [axis_segments(world, world[..., :3, 3], 3 * size) for world, size in joints]
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def trail_segments(points: np.ndarray, alpha: np.ndarray, past: np.ndarray, keep: np.ndarray):
    """``(ends (2s, 3), colors (2s, 4))`` of a trail: ``points`` (m, 3) world
    space, ``alpha`` (m,), ``past`` (m,) bool, ``keep`` (m - 1,) bool, False
    where a looping clip wraps (no segment there)."""
    colors = np.empty((len(points), 4))
    colors[:] = (*TRAIL_FUTURE, 1.0)
    colors[past] = (*TRAIL_PAST, 1.0)
    colors[:, 3] = alpha
    starts = np.flatnonzero(keep)                  # no segment across a loop's wrap
    segments = np.stack([starts, starts + 1], axis=1).reshape(-1)
    return points[segments], colors[segments]


class LinesPass:
    """The grid (rebuilt when the camera's framing box changes), the joint axes, the trail."""

    def __init__(self):
        self.program = gl_draw.load_program("lines")
        self.grid = gl_draw.LineBuffer(self.program)
        self.axes = gl_draw.LineBuffer(self.program)
        self.trail = gl_draw.LineBuffer(self.program)
        self._grid_for = None
        self.grid_step = 1.0                        # world units between grid lines

    def update_grid(self, camera: Camera) -> None:
        """Lay the grid out again under the camera's framing box when it moved."""
        if camera.bounds_low is None:
            return
        key = (tuple(camera.bounds_low), tuple(camera.bounds_high))
        if key != self._grid_for:
            points, colors, self.grid_step = grid_lines(camera.bounds_low, camera.bounds_high)
            self.grid.set(points, colors)
            self._grid_for = key

    def draw_grid(self, view_proj: np.ndarray) -> None:
        """Floor grid and world axes (one pixel wide)."""
        with gl_draw.using(self.program, view_proj):
            self.grid.draw()

    def draw_joint_axes(self, view_proj: np.ndarray, joints: list) -> None:
        """Each joint's local x, y, z (red, green, blue): ``joints`` as in
        :func:`joint_axis_segments`."""
        points = joint_axis_segments(joints)
        if not len(points):
            return
        with gl_draw.using(self.program, view_proj):
            self.axes.set(points, np.tile(np.repeat(AXIS_COLORS, 2, axis=0), (len(points) // 6, 1)))
            self.axes.draw(AXES_WIDTH)

    def draw_trail(self, view_proj: np.ndarray, ui) -> None:
        """The selected joint's path over the past (orange: where it was) and
        next (blue) second, fading out away from now (alpha blended), broken
        where a looping clip wraps; nothing without a ``ui`` or a trail."""
        trail = ui.trail() if ui is not None else None
        if trail is None:
            return
        points, alpha = trail
        past, keep = ui.trail_style()
        ends, colors = trail_segments(points, alpha, past, keep)
        with gl_draw.blended(), gl_draw.using(self.program, view_proj):
            self.trail.set(ends, colors)
            self.trail.draw(TRAIL_WIDTH)
