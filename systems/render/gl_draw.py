"""Small OpenGL drawing helpers over pyglet's GL bindings: the only module
of systems/render that calls GL itself (imports GL: only the window and the
offscreen renderer import the render modules).

* :class:`LineBuffer`: coloured segments (one dynamic buffer, one draw call).
* :class:`CubeInstances`: a unit cube drawn once per instance with
  ``glDrawArraysInstanced`` (per-instance centre, size and colour with alpha).
* :class:`MeshBuffer`: a static triangle mesh drawn instanced, with its
  :class:`MorphTargets` (the morph deltas, a float texture) if it has any;
  :class:`PaletteTexture`: the joint matrices of every instance;
  :class:`MorphWeights`: the morph weights of every instance;
  :class:`TintTexture`: a colour with alpha per instance (the ghosts').
* :func:`load_program`, :func:`using`: the shader programs of
  ``assets/shaders`` and one pass's use of one (``view_proj``, light).
* :func:`load_texture`, :func:`bind_texture`: diffuse images.
* :func:`begin_frame`, :func:`depth_tested`, :func:`clear_depth`,
  :func:`depth_test_suspended`, :func:`blended`, :func:`set_blending`,
  :func:`translucent`, :func:`back_faces_culled`, :func:`wireframe`: the
  GL state the passes switch.

Positions are world space; ``view_proj`` maps them to clip space.
"""
from __future__ import annotations

import contextlib
import ctypes
import os

import numpy as np
import pyglet
from pyglet import gl
from pyglet.graphics.shader import Shader, ShaderProgram

SHADERS = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "assets", "shaders")
TRIANGLES = gl.GL_TRIANGLES     # the primitive of pyglet vertex lists of triangles (ui_draw)
# world space, unit length: towards the light of the shaded programs (cubes, skinned)
LIGHT = np.array([0.4, 0.8, 0.45]) / np.linalg.norm([0.4, 0.8, 0.45])


def shader_source(name: str, kind: str, defines: tuple[str, ...] = ()) -> str:
    """The text of ``assets/shaders/<name>.<kind>`` (kind "vert" or "frag"),
    ``#define D 1`` for each of ``defines`` inserted after its ``#version`` line."""
    with open(os.path.join(SHADERS, f"{name}.{kind}")) as handle:
        text = handle.read()
    if defines:
        version, _, rest = text.partition("\n")
        text = version + "\n" + "".join(f"#define {define} 1\n" for define in defines) + rest
    return text


def load_program(name: str, defines: tuple[str, ...] = ()) -> ShaderProgram:
    """Compile ``assets/shaders/<name>.vert`` and ``.frag`` (with ``defines``,
    see :func:`shader_source`)."""
    return ShaderProgram(*(Shader(shader_source(name, kind, defines), "vertex" if kind == "vert" else "fragment")
                           for kind in ("vert", "frag")))


def set_matrix(program: ShaderProgram, name: str, matrix: np.ndarray) -> None:
    """Upload a numpy 4x4 (column vectors) as a GLSL mat4 (column-major)."""
    program[name] = tuple(float(x) for x in np.asarray(matrix).flatten(order="F"))


@contextlib.contextmanager
def using(program: ShaderProgram, view_proj: np.ndarray, lit: bool = False):
    """``program`` in use for one pass: ``view_proj`` (world -> clip) set,
    and ``light_dir`` (:data:`LIGHT`) when ``lit``; stopped afterwards."""
    program.use()
    set_matrix(program, "view_proj", view_proj)
    if lit:
        program["light_dir"] = tuple(LIGHT)
    try:
        yield program
    finally:
        program.stop()


def load_texture(path: str | None):
    """A pyglet texture of ``path``, or None if there is none or it cannot be decoded."""
    if not path:
        return None
    try:
        return pyglet.image.load(path).get_texture()
    except Exception:            # an unsupported or broken image: draw the colour only
        return None


def bind_texture(texture, unit: int) -> None:
    """Bind a pyglet ``texture`` to texture unit ``unit``."""
    gl.glActiveTexture(gl.GL_TEXTURE0 + unit)
    gl.glBindTexture(texture.target, texture.id)


# --- GL state of the passes

def begin_frame(width: int, height: int, background) -> None:
    """Viewport over ``width`` x ``height`` framebuffer pixels, cleared to
    ``background`` (RGBA 0..1) and depth 1."""
    gl.glViewport(0, 0, width, height)
    gl.glClearColor(*background)
    gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)


@contextlib.contextmanager
def depth_tested():
    """Depth testing on (``LEQUAL``: lines drawn twice at one depth still show)."""
    gl.glEnable(gl.GL_DEPTH_TEST)
    gl.glDepthFunc(gl.GL_LEQUAL)
    try:
        yield
    finally:
        gl.glDisable(gl.GL_DEPTH_TEST)


def clear_depth() -> None:
    """Forget the depths drawn so far (what follows shows through them)."""
    gl.glClear(gl.GL_DEPTH_BUFFER_BIT)


@contextlib.contextmanager
def depth_test_suspended():
    """Depth testing off (2D drawing on top); as it was afterwards."""
    depth = gl.glIsEnabled(gl.GL_DEPTH_TEST)
    gl.glDisable(gl.GL_DEPTH_TEST)
    try:
        yield
    finally:
        if depth:
            gl.glEnable(gl.GL_DEPTH_TEST)


def set_blending(on: bool) -> None:
    """Alpha blending (source alpha over what is drawn) on, or off."""
    if on:
        gl.glEnable(gl.GL_BLEND)
        gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)
    else:
        gl.glDisable(gl.GL_BLEND)


@contextlib.contextmanager
def blended():
    """Alpha blending inside (:func:`set_blending`), off afterwards."""
    set_blending(True)
    try:
        yield
    finally:
        set_blending(False)


@contextlib.contextmanager
def translucent():
    """Alpha blending on and depth writes off inside: what is drawn is
    hidden by what is in front of it but hides nothing drawn later; the
    colour blends, the framebuffer's alpha stays opaque.  Blending off and
    depth writes on afterwards."""
    gl.glEnable(gl.GL_BLEND)
    gl.glBlendFuncSeparate(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA, gl.GL_ZERO, gl.GL_ONE)
    gl.glDepthMask(gl.GL_FALSE)
    try:
        yield
    finally:
        gl.glDepthMask(gl.GL_TRUE)
        set_blending(False)


@contextlib.contextmanager
def back_faces_culled(front: str | None):
    """Faces seen from behind are not drawn inside, ``front`` saying how a
    face seen from the front winds on screen ("ccw" or "cw"; None: nothing
    is culled); no culling afterwards."""
    if front is not None:
        gl.glFrontFace(gl.GL_CCW if front == "ccw" else gl.GL_CW)
        gl.glCullFace(gl.GL_BACK)
        gl.glEnable(gl.GL_CULL_FACE)
    try:
        yield
    finally:
        if front is not None:
            gl.glDisable(gl.GL_CULL_FACE)
            gl.glFrontFace(gl.GL_CCW)


@contextlib.contextmanager
def wireframe(on: bool):
    """Triangles drawn as their edges when ``on``; filled again afterwards."""
    if on:
        gl.glPolygonMode(gl.GL_FRONT_AND_BACK, gl.GL_LINE)
    try:
        yield
    finally:
        gl.glPolygonMode(gl.GL_FRONT_AND_BACK, gl.GL_FILL)


class _Buffer:
    """One GL array buffer that grows as needed (float32 data)."""

    def __init__(self):
        self.id = gl.GLuint()
        gl.glGenBuffers(1, ctypes.byref(self.id))
        self.capacity = 0

    def upload(self, data: np.ndarray) -> None:
        data = np.ascontiguousarray(data, dtype=np.float32)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.id)
        if data.nbytes > self.capacity:
            self.capacity = max(data.nbytes, 2 * self.capacity, 1024)
            gl.glBufferData(gl.GL_ARRAY_BUFFER, self.capacity, None, gl.GL_DYNAMIC_DRAW)
        if data.nbytes:
            gl.glBufferSubData(gl.GL_ARRAY_BUFFER, 0, data.nbytes, data.ctypes.data)

    def delete(self) -> None:
        if self.id.value:
            gl.glDeleteBuffers(1, ctypes.byref(self.id))
            self.id = gl.GLuint()


def _attribute(program: ShaderProgram, name: str, size: int, stride: int, offset: int,
               divisor: int = 0) -> None:
    location = gl.glGetAttribLocation(program.id, name.encode())
    if location < 0:
        return
    gl.glEnableVertexAttribArray(location)
    gl.glVertexAttribPointer(location, size, gl.GL_FLOAT, gl.GL_FALSE, stride, ctypes.c_void_p(offset))
    gl.glVertexAttribDivisor(location, divisor)


class _VertexArray:
    def __init__(self):
        self.id = gl.GLuint()
        gl.glGenVertexArrays(1, ctypes.byref(self.id))

    def bind(self) -> None:
        gl.glBindVertexArray(self.id)

    def delete(self) -> None:
        if self.id.value:
            gl.glDeleteVertexArrays(1, ctypes.byref(self.id))
            self.id = gl.GLuint()


_WIDE_LINES = [True]


def _line_width(width: float) -> None:
    """Wide lines where the driver allows them (core profiles may refuse > 1)."""
    if width != 1.0 and not _WIDE_LINES[0]:
        return
    try:
        gl.glLineWidth(width)
    except gl.GLException:
        _WIDE_LINES[0] = False


class LineBuffer:
    """Segments with per-vertex RGBA colour: ``set(points (2n, 3), colors (2n, 4))``."""

    def __init__(self, program: ShaderProgram):
        self.program = program
        self.vao = _VertexArray()
        self.buffer = _Buffer()
        self.count = 0
        self.vao.bind()
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self.buffer.id)
        self.buffer.upload(np.zeros((1, 7)))
        _attribute(program, "position", 3, 28, 0)
        _attribute(program, "color", 4, 28, 12)
        gl.glBindVertexArray(0)

    def set(self, points: np.ndarray, colors: np.ndarray) -> None:
        points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        colors = np.broadcast_to(np.asarray(colors, dtype=np.float32), (len(points), 4))
        self.buffer.upload(np.hstack([points, colors]))
        self.count = len(points)

    def draw(self, width: float = 1.0) -> None:
        if self.count == 0:
            return
        self.vao.bind()
        _line_width(width)
        gl.glDrawArrays(gl.GL_LINES, 0, self.count)
        _line_width(1.0)
        gl.glBindVertexArray(0)

    def delete(self) -> None:
        self.buffer.delete()
        self.vao.delete()


def _cube_vertices() -> np.ndarray:
    """36 vertices (corner xyz in [-0.5, 0.5], normal xyz) of a unit cube,
    every face counter-clockwise seen from outside (so back faces can be culled)."""
    rows = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            normal = np.zeros(3)
            normal[axis] = sign
            u, v = [a for a in range(3) if a != axis]
            quad = []
            for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                corner = np.zeros(3)
                corner[axis] = 0.5 * sign
                corner[u], corner[v] = 0.5 * du, 0.5 * dv
                quad.append(corner)
            outward = np.dot(np.cross(quad[1] - quad[0], quad[2] - quad[0]), normal) > 0
            for k in (0, 1, 2, 0, 2, 3) if outward else (0, 2, 1, 0, 3, 2):
                rows.append(np.concatenate([quad[k], normal]))
    return np.array(rows, dtype=np.float32)


class CubeInstances:
    """A cube per instance: ``set(centers (n, 3), sizes (n,), colors (n, 3)
    or (n, 4))``, RGB 0..1 (opaque) or RGBA (blend it: :func:`translucent`)."""

    def __init__(self, program: ShaderProgram):
        self.program = program
        self.vao = _VertexArray()
        self.mesh = _Buffer()
        self.instances = _Buffer()
        self.count = 0
        self.vao.bind()
        self.mesh.upload(_cube_vertices())
        _attribute(program, "corner", 3, 24, 0)
        _attribute(program, "normal", 3, 24, 12)
        self.instances.upload(np.zeros((1, 8)))
        _attribute(program, "center", 3, 32, 0, divisor=1)
        _attribute(program, "size", 1, 32, 12, divisor=1)
        _attribute(program, "color", 4, 32, 16, divisor=1)
        gl.glBindVertexArray(0)

    def set(self, centers: np.ndarray, sizes, colors: np.ndarray) -> None:
        centers = np.asarray(centers, dtype=np.float32).reshape(-1, 3)
        n = len(centers)
        rows = np.ones((n, 8), np.float32)
        rows[:, :3] = centers
        rows[:, 3] = np.broadcast_to(np.asarray(sizes, dtype=np.float32), (n,))
        colors = np.asarray(colors, dtype=np.float32)
        rows[:, 4:4 + colors.shape[-1]] = colors         # RGB: alpha stays 1
        self.instances.upload(rows)
        self.count = n

    def draw(self) -> None:
        if self.count == 0:
            return
        self.vao.bind()
        gl.glDrawArraysInstanced(gl.GL_TRIANGLES, 0, 36, self.count)
        gl.glBindVertexArray(0)

    def delete(self) -> None:
        self.mesh.delete()
        self.instances.delete()
        self.vao.delete()


class MeshBuffer:
    """One triangle mesh: positions, normals, 4 joint indices and 4 weights
    per vertex (static), its index buffer and its morph targets' texture
    (``morph``, or None); drawn instanced."""

    def __init__(self, program: ShaderProgram, vertices, normals, joints, weights, faces, uvs=None,
                 morph: "MorphTargets | None" = None):
        """``morph``: the mesh's morph deltas (owned from now on: freed with
        the buffer), None for a mesh without targets."""
        self.program = program
        self.morph = morph
        self.vao = _VertexArray()
        self.data = _Buffer()
        self.vao.bind()
        rows = np.hstack([np.asarray(vertices, np.float32), np.asarray(normals, np.float32),
                          np.asarray(joints, np.float32), np.asarray(weights, np.float32)])
        self.data.upload(rows)
        for name, size, offset in (("position", 3, 0), ("normal", 3, 12), ("joints", 4, 24),
                                   ("weights", 4, 40)):
            _attribute(program, name, size, 56, offset)
        self.heat = _Buffer()
        self.heat.upload(np.zeros(len(rows), np.float32))
        _attribute(program, "heat", 1, 4, 0)
        self.uv = _Buffer()
        self.uv.upload(np.zeros((len(rows), 2), np.float32) if uvs is None else np.asarray(uvs, np.float32))
        _attribute(program, "uv", 2, 8, 0)
        self.indices = gl.GLuint()
        gl.glGenBuffers(1, ctypes.byref(self.indices))
        gl.glBindBuffer(gl.GL_ELEMENT_ARRAY_BUFFER, self.indices)
        index = np.ascontiguousarray(faces, dtype=np.uint32)
        gl.glBufferData(gl.GL_ELEMENT_ARRAY_BUFFER, index.nbytes, index.ctypes.data, gl.GL_STATIC_DRAW)
        self.count = index.size
        gl.glBindVertexArray(0)

    def set_heat(self, values: np.ndarray) -> None:
        """Per-vertex values in [0, 1] for the weights view."""
        self.heat.upload(np.asarray(values, np.float32))

    def draw(self, instances: int = 1) -> None:
        """One draw call for ``instances`` copies (gl_InstanceID picks the palette row)."""
        self.vao.bind()
        gl.glDrawElementsInstanced(gl.GL_TRIANGLES, self.count, gl.GL_UNSIGNED_INT, None, instances)
        gl.glBindVertexArray(0)

    def delete(self) -> None:
        self.data.delete()
        self.heat.delete()
        self.uv.delete()
        if self.morph is not None:
            self.morph.delete()
            self.morph = None
        if self.indices.value:
            gl.glDeleteBuffers(1, ctypes.byref(self.indices))
            self.indices = gl.GLuint()
        self.vao.delete()


def max_texture_size() -> int:
    """GL_MAX_TEXTURE_SIZE: the most texels a row (and rows) a 2D texture may have."""
    limit = gl.GLint()
    gl.glGetIntegerv(gl.GL_MAX_TEXTURE_SIZE, ctypes.byref(limit))
    return int(limit.value)


def _data_texture() -> gl.GLuint:
    """A new 2D texture, bound to the active unit, read texel by texel
    (nearest filtering, no mipmaps: complete for ``texelFetch``)."""
    texture = gl.GLuint()
    gl.glGenTextures(1, ctypes.byref(texture))
    gl.glBindTexture(gl.GL_TEXTURE_2D, texture)
    for parameter in (gl.GL_TEXTURE_MIN_FILTER, gl.GL_TEXTURE_MAG_FILTER):
        gl.glTexParameteri(gl.GL_TEXTURE_2D, parameter, gl.GL_NEAREST)
    return texture


def _upload_rows(texture, unit: int, current: tuple, size: tuple, internal, layout,
                 data: np.ndarray) -> tuple:
    """Bind ``texture`` on ``unit`` and write ``data`` (float32, C order) as
    its ``size`` (width, height) texels: a new image when the size changed
    from ``current``, else in place.  Returns the size now held."""
    gl.glActiveTexture(gl.GL_TEXTURE0 + unit)
    gl.glBindTexture(gl.GL_TEXTURE_2D, texture)
    if size != current:
        gl.glTexImage2D(gl.GL_TEXTURE_2D, 0, internal, size[0], size[1], 0, layout, gl.GL_FLOAT,
                        data.ctypes.data)
    else:
        gl.glTexSubImage2D(gl.GL_TEXTURE_2D, 0, 0, 0, size[0], size[1], layout, gl.GL_FLOAT,
                           data.ctypes.data)
    return size


def _delete_texture(texture: gl.GLuint) -> gl.GLuint:
    if texture.value:
        gl.glDeleteTextures(1, ctypes.byref(texture))
    return gl.GLuint()


class _UnitTexture:
    """A float data texture (:func:`_data_texture`) that lives on texture
    unit :attr:`UNIT`: made there, written whole by :meth:`_write` (a new
    image when its size changes) and left bound there."""

    UNIT = 0

    def __init__(self):
        gl.glActiveTexture(gl.GL_TEXTURE0 + self.UNIT)
        self.texture = _data_texture()
        self.size = (0, 0)

    def _write(self, size: tuple, internal, layout, data: np.ndarray) -> None:
        self.size = _upload_rows(self.texture, self.UNIT, self.size, size, internal, layout, data)

    def bind(self, unit: int | None = None) -> None:
        gl.glActiveTexture(gl.GL_TEXTURE0 + (self.UNIT if unit is None else unit))
        gl.glBindTexture(gl.GL_TEXTURE_2D, self.texture)

    def delete(self) -> None:
        self.texture = _delete_texture(self.texture)


class PaletteTexture(_UnitTexture):
    """Joint matrices of many instances for the skinning shader: an RGBA32F
    texture, one row per instance, one column of a (column-major) 4x4 per
    texel, read with texelFetch(ivec2(4 * matrix + column, instance)).
    Unit 0 (never disturb unit 1)."""

    def __init__(self):
        super().__init__()
        self.max_size = max_texture_size()

    def upload(self, matrices: np.ndarray) -> None:
        """``matrices`` (n, M, 4, 4) (or (M, 4, 4): one instance), column
        vectors; n and 4 * M must not exceed ``max_size`` (draw in chunks)."""
        matrices = np.asarray(matrices, np.float32)
        if matrices.ndim == 3:
            matrices = matrices[None]
        rows = np.ascontiguousarray(np.swapaxes(matrices, -1, -2)).reshape(len(matrices), -1, 4)
        self._write((rows.shape[1], rows.shape[0]), gl.GL_RGBA32F, gl.GL_RGBA, rows)


class MorphTargets(_UnitTexture):
    """The position and normal deltas of one mesh's T morph targets (static)
    for the vertex shader: one RGB32F texture, ``width`` texels a row and
    ``rows = ceil(V / width)`` rows per target.  Target ``t``'s delta of
    vertex ``v`` is texel ``(v % width, t * rows + v // width)`` for the
    position and ``(v % width, (T + t) * rows + v // width)`` for the normal
    (all position deltas first, then all normal deltas; the last row of a
    target is padded with zeros).  ``width`` defaults to ``min(V,
    GL_MAX_TEXTURE_SIZE)``; the ``2 * T * rows`` rows must fit as well
    (:meth:`fits`; 16,384 on llvmpipe: 8,192 targets of 16,384 vertices).
    Bound to texture unit :attr:`UNIT`."""

    UNIT = 2

    def __init__(self, positions: np.ndarray, normals: np.ndarray, width: int | None = None):
        """``positions``, ``normals``: (T, V, 3) deltas; ValueError if they do not fit."""
        positions = np.asarray(positions, np.float32)
        normals = np.asarray(normals, np.float32)
        self.count, vertices = positions.shape[:2]
        limit = max_texture_size()
        self.width, self.rows = self.layout(vertices, limit, width)
        height = 2 * self.count * self.rows
        if not (0 < self.width <= limit and 0 < height <= limit) or normals.shape != positions.shape:
            raise ValueError(f"{self.count} morph targets of {vertices} vertices do not fit a "
                             f"{limit} x {limit} texture")
        texels = np.zeros((2, self.count, self.rows * self.width, 3), np.float32)
        texels[0, :, :vertices] = positions
        texels[1, :, :vertices] = normals
        super().__init__()
        self._write((self.width, height), gl.GL_RGB32F, gl.GL_RGB, texels)

    @staticmethod
    def layout(vertices: int, limit: int, width: int | None = None) -> tuple[int, int]:
        """``(width, rows per target)`` for ``vertices`` under a texture size ``limit``."""
        width = max(1, min(vertices, limit) if width is None else int(width))
        return width, max(1, -(-vertices // width))

    @classmethod
    def fits(cls, count: int, vertices: int, limit: int) -> bool:
        """Whether ``count`` targets of ``vertices`` vertices fit a texture of ``limit`` texels a side."""
        _, rows = cls.layout(vertices, limit)
        return 0 < 2 * count * rows <= limit


class TintTexture(_UnitTexture):
    """A colour per instance for the vertex shader: an RGBA32F texture of
    one row, texel ``i`` = instance ``i``'s RGBA (0..1), read with
    ``texelFetch(ivec2(instance, 0))``.  Bound to texture unit :attr:`UNIT`."""

    UNIT = 4

    def upload(self, colors: np.ndarray) -> None:
        """``colors`` (n, 4) RGBA, n at most GL_MAX_TEXTURE_SIZE (draw in
        chunks); left bound to :attr:`UNIT`."""
        colors = np.ascontiguousarray(colors, np.float32).reshape(1, -1, 4)
        self._write((colors.shape[1], 1), gl.GL_RGBA32F, gl.GL_RGBA, colors)


class MorphWeights(_UnitTexture):
    """The morph weights of many instances for the vertex shader: an RG32F
    texture, one row per instance, texel ``k`` = (target index, weight) of
    the instance's ``k``-th nonzero weight, read with ``texelFetch(ivec2(k,
    instance))``; a weight of 0 ends the row (see
    ``systems.render.meshes.instance_morphs``).  Bound to texture unit
    :attr:`UNIT`."""

    UNIT = 3

    def upload(self, entries: np.ndarray) -> None:
        """``entries`` (n, K, 2): (target, weight) per instance; n and K at
        most GL_MAX_TEXTURE_SIZE (draw in chunks); left bound to :attr:`UNIT`."""
        entries = np.ascontiguousarray(entries, np.float32)
        self._write((entries.shape[1], entries.shape[0]), gl.GL_RG32F, gl.GL_RG, entries)
