"""Morph targets drawn on the GPU (systems/render/meshes.py, gl_draw.py,
assets/shaders/skinned.vert): deltas in a float texture per mesh, each
character's nonzero weights in a texture row, applied in the vertex shader
before skinning.

Transform feedback reads back the shader's morphed and skinned positions and
normals and compares them with a CPU reference (``positions = base + sum_t
w_t * delta_t``, normals likewise, then the existing CPU skinning,
game/anim/skinning.py ``skin_cpu``).  Tolerances: positions within 1e-5 of
the mesh's size (as the skinning test), normals (unit length) within 1e-5
(measured here: 1.3e-7 and 4.8e-7 at worst).  The program compiled without
MORPH_TARGETS (meshes drawn unmorphed) is checked against weights 0.

Needs a real GL context (the ``window`` fixture: pyglet headless through EGL).
"""
import dataclasses
import os
from types import SimpleNamespace

import numpy as np
import pytest

from feedback import capture, feedback_program
from test_render_offscreen import ROOT, background_mask

SIZE = (320, 240)
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")
MORPH_CUBE = "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"
POSITION_TOLERANCE = 1e-5       # of the mesh's size
NORMAL_TOLERANCE = 1e-5         # unit normals, absolute


# --- the CPU reference


def effective_weights(mesh, weights: np.ndarray) -> np.ndarray:
    """(n, T) float64: ``weights``, the mesh's default where not finite (as the renderer)."""
    weights = np.asarray(weights, np.float64)
    return np.where(np.isfinite(weights), weights, np.asarray(mesh.morph_defaults, np.float64))


def morph_cpu(mesh, weights: np.ndarray):
    """Node-space positions and normals of ``mesh`` at its weights (T,):
    ``base + sum_t w_t * delta_t`` (float64; normals not renormalised)."""
    w = np.asarray(weights, np.float64)
    positions = mesh.vertices.astype(np.float64) + np.einsum("t,tvi->vi", w, mesh.morph_positions.astype(np.float64))
    normals = mesh.normals.astype(np.float64) + np.einsum("t,tvi->vi", w, mesh.morph_normals.astype(np.float64))
    return positions, normals


def morph_and_skin_cpu(mesh, weights: np.ndarray, palette: np.ndarray, rigid: np.ndarray):
    """World positions and unit normals: :func:`morph_cpu`, then ``skin_cpu``
    (game/anim/skinning.py) on the morphed vertices."""
    from game.anim import skinning
    positions, normals = morph_cpu(mesh, weights)
    reference = getattr(skinning, "morph_vertices", None)    # game/anim's own, where it exists
    if reference is not None:
        theirs = reference(mesh, np.asarray(weights, np.float64))
        assert np.allclose(theirs[0], positions, atol=1e-9) and np.allclose(theirs[1], normals, atol=1e-9)
    joints, influence, _ = skinning.pack_weights(mesh)
    morphed = dataclasses.replace(mesh, vertices=positions, normals=normals)
    return skinning.skin_cpu(morphed, palette, joints, influence, rigid)


# --- the per-character weights (numpy; ``window``: systems.render imports GL)


def test_instance_morphs_keeps_nonzero_weights_in_order_and_nan_as_default(window):
    from systems.render.meshes import instance_morphs
    mesh = SimpleNamespace(morph_count=3, morph_defaults=np.array([0.0, 0.5, 0.0], np.float32))
    weights = np.array([[9.0, 0.2, 0.0, 0.7, 9.0],         # slots 1..3 are this mesh's
                        [9.0, 0.0, 0.0, 0.0, 9.0],
                        [9.0, np.nan, np.nan, -0.25, 9.0],  # NaN: the default (0.0, 0.5)
                        [9.0, np.inf, 0.3, 0.0, 9.0]])
    entries = instance_morphs(SimpleNamespace(weights=weights), mesh, 1)
    assert entries.dtype == np.float32 and entries.shape == (4, 2, 2)
    assert entries[0].tolist() == [[0.0, pytest.approx(0.2)], [2.0, pytest.approx(0.7)]]
    assert entries[1].tolist() == [[0.0, 0.0], [0.0, 0.0]]              # weight 0 ends a row
    assert entries[2].tolist() == [[1.0, 0.5], [2.0, -0.25]]
    assert entries[3].tolist() == [[1.0, pytest.approx(0.3)], [0.0, 0.0]]


def test_instance_morphs_of_zero_weights_reads_nothing(window):
    from systems.render.meshes import instance_morphs
    mesh = SimpleNamespace(morph_count=2, morph_defaults=np.zeros(2, np.float32))
    group = SimpleNamespace(weights=np.array([[0.0, np.nan], [np.nan, 0.0]]))
    assert instance_morphs(group, mesh, 0).shape == (2, 0, 2)
    assert instance_morphs(SimpleNamespace(weights=np.zeros((0, 2))), mesh, 0).shape == (0, 0, 2)


# --- the deltas' texture layout


def test_layout_keeps_rows_within_the_texture_size(window):
    from systems.render.gl_draw import MorphTargets, max_texture_size
    assert MorphTargets.layout(15_000, 16_384) == (15_000, 1)
    assert MorphTargets.layout(40_000, 16_384) == (16_384, 3)       # a target takes 3 rows
    assert MorphTargets.layout(4_224, 16_384, width=1_000) == (1_000, 5)
    assert MorphTargets.fits(64, 15_000, 16_384) and MorphTargets.fits(2_000, 40_000, 16_384)
    assert not MorphTargets.fits(3_000, 40_000, 16_384)             # 2 * 3000 * 3 rows
    assert max_texture_size() >= 1024


# --- transform feedback: the shader's output against the CPU reference


class _RawUniforms:
    """The int uniforms of a raw GL program, set as on a pyglet ShaderProgram
    (so the renderer's :func:`set_morphs` sets the feedback program's)."""

    def __init__(self, program: int):
        self.id = program

    def __setitem__(self, name: str, value: int) -> None:
        from pyglet import gl
        location = gl.glGetUniformLocation(self.id, name.encode())
        assert location >= 0, name
        gl.glUniform1i(location, int(value))


def feedback(group, mesh, width=None, morphed=True):
    """Every instance's (gl_Position, normalised v_normal) of ``mesh`` drawn
    by assets/shaders/skinned.vert (its MORPH_TARGETS program when
    ``morphed``) for ``group``'s characters in one instanced draw
    (view_proj = identity), the textures and uniforms set by the renderer's
    own functions: (n, V, 4), (n, V, 3)."""
    from pyglet import gl

    from game.anim import skinning
    from systems.render import gl_draw
    from systems.render.meshes import instance_matrices, instance_morphs, set_morphs
    source = gl_draw.shader_source("skinned", "vert", ("MORPH_TARGETS",) if morphed else ())
    program = feedback_program(source, ["gl_Position", "v_normal"])
    gl.glUseProgram(program)
    identity = (gl.GLfloat * 16)(*np.eye(4, dtype=np.float32).flatten())
    gl.glUniformMatrix4fv(gl.glGetUniformLocation(program, b"view_proj"), 1, gl.GL_FALSE, identity)
    uniforms = _RawUniforms(program)
    palette, weights_texture = gl_draw.PaletteTexture(), gl_draw.MorphWeights()
    uniforms["palette"] = 0
    joints, weights, _ = skinning.pack_weights(mesh)
    morph = gl_draw.MorphTargets(mesh.morph_positions, mesh.morph_normals, width) if morphed else None
    buffer = gl_draw.MeshBuffer(SimpleNamespace(id=program), mesh.vertices, mesh.normals, joints, weights,
                                mesh.faces, morph=morph)
    skinned = len(mesh.bone_joints) > 0
    matrices = instance_matrices(group, mesh, skinned)
    uniforms["skinned"] = int(skinned)
    uniforms["rigid_index"] = matrices.shape[1] - 1
    palette.upload(matrices)
    palette.bind(0)
    if morphed:
        uniforms["morph_deltas"] = gl_draw.MorphTargets.UNIT
        uniforms["morph_weights"] = gl_draw.MorphWeights.UNIT
        morphs = instance_morphs(group, mesh, 0)
        set_morphs(uniforms, morph, morphs)
        weights_texture.upload(morphs)
    result = capture(buffer, len(mesh.vertices), group.count, 7)
    buffer.delete()
    palette.delete()
    weights_texture.delete()
    gl.glUseProgram(0)
    gl.glDeleteProgram(program)
    normals = result[..., 4:].astype(np.float64)
    length = np.linalg.norm(normals, axis=-1, keepdims=True)
    return result[..., :4], np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)


def compare(group, mesh, positions, normals):
    """The worst position error (of the mesh size) and normal error of every
    instance against :func:`morph_and_skin_cpu`; asserts w == 1."""
    from game.anim import skinning
    from systems.render.meshes import instance_matrices
    skinned = len(mesh.bone_joints) > 0
    rigid = instance_matrices(group, mesh, False)[:, 0]
    weights = effective_weights(mesh, group.weights)
    position_error = normal_error = 0.0
    for k in range(group.count):
        palette = skinning.joint_palette(group.world[k], mesh) if skinned else np.zeros((0, 4, 4))
        cpu, cpu_normals = morph_and_skin_cpu(mesh, weights[k], palette, rigid[k])
        size = float(np.ptp(cpu, axis=0).max())
        assert np.allclose(positions[k, :, 3], 1.0)
        position_error = max(position_error, np.abs(positions[k, :, :3] - cpu).max() / size)
        normal_error = max(normal_error, np.abs(normals[k] - cpu_normals).max())
    return position_error, normal_error


def with_synthetic_targets(mesh, count: int, seed: int = 7):
    """A copy of ``mesh`` with ``count`` smooth position and normal delta
    fields (known, seeded); default weights 0.3 for target 0, else 0."""
    rng = np.random.default_rng(seed)
    base = mesh.vertices.astype(np.float64)
    size = float(np.ptp(base, axis=0).max())
    phase = rng.uniform(0, 2 * np.pi, (count, 1, 3))
    scale = rng.uniform(1, 6, (count, 1, 3)) / size
    defaults = np.zeros(count, np.float32)
    defaults[0] = 0.3
    return dataclasses.replace(
        mesh, morph_names=[f"synthetic{t}" for t in range(count)], morph_defaults=defaults,
        morph_positions=(0.1 * size * np.sin(base[None] * scale + phase)).astype(np.float32),
        morph_normals=(0.3 * np.cos(base[None] * scale[:, :, ::-1] + phase)).astype(np.float32))


def posed(model, seconds: list[float]):
    """A stand-in group: ``model``'s characters at ``seconds`` (world poses
    from the real systems), identity placements, weights to be written."""
    from game.app.world import World
    world = World()
    try:
        for value in seconds:
            world.spawn(model, seconds=value, speed=0.0)
        world.step(0.0)
        group = next(iter(world.store))
        return SimpleNamespace(count=group.count, world=group.world.copy(),
                               placement=group.placement.copy(), weights=None)
    finally:
        world.close()


@pytest.mark.parametrize("targets, width", [(2, None), (2, 1000), (64, 1000)])
def test_morphed_and_skinned_positions_and_normals_match_the_cpu_reference(window, targets, width):
    """animation_with_skeleton.fbx's skinned mesh (4,224 vertices) with
    synthetic targets, three characters at different times and different
    weights (one NaN: the default), in one instanced draw; ``width`` 1000
    lays each target over 5 texture rows; 64 targets with sparse weights
    (most zero: skipped)."""
    from game.io.load import load_model
    model = load_model(FBX)
    assert len(model.meshes[0].bone_joints) > 0 and len(model.meshes[0].vertices) > 4000
    mesh = with_synthetic_targets(model.meshes[0], targets)
    group = posed(model, [0.4, 0.8, 1.2])
    if targets == 2:
        group.weights = np.array([[0.7, 0.0], [0.25, -0.5], [np.nan, 1.0]])
    else:
        rng = np.random.default_rng(3)
        group.weights = np.where(rng.uniform(size=(3, targets)) < 0.1, rng.uniform(-1, 1, (3, targets)), 0.0)
        group.weights[2, 0] = np.nan
    window.switch_to()
    positions, normals = feedback(group, mesh, width)
    position_error, normal_error = compare(group, mesh, positions, normals)
    still, still_normals = feedback(group, mesh, morphed=False)          # the program without morph code
    size = float(np.ptp(positions[0, :, :3], axis=0).max())
    assert np.abs(positions - still).max(axis=(1, 2)).min() > 1e-2 * size     # every instance morphed
    zero = SimpleNamespace(**{**vars(group), "weights": np.zeros_like(group.weights)})
    plain_errors = compare(zero, mesh, still, still_normals)              # = the weights-0 reference
    assert plain_errors[0] < POSITION_TOLERANCE and plain_errors[1] < NORMAL_TOLERANCE, plain_errors
    assert np.abs(positions[0] - positions[1]).max() > 1e-2 * size
    assert position_error < POSITION_TOLERANCE, position_error
    assert normal_error < NORMAL_TOLERANCE, normal_error


@pytest.mark.parametrize("weights", [[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.75], [np.nan, np.nan]]])
def test_animated_morph_cube_matches_the_cpu_reference(window, models, weights):
    """AnimatedMorphCube.gltf (a rigid mesh, no joints, two targets) at given
    weights, five characters in one draw; NaN weights are the defaults (0)."""
    from game.io.load import load_model
    model = load_model(os.path.join(models, MORPH_CUBE))
    mesh = model.meshes[0]
    assert mesh.morph_count == 2 and len(mesh.bone_joints) == 0
    group = posed(model, [0.0] * len(weights))
    group.weights = np.array(weights)
    window.switch_to()
    positions, normals = feedback(group, mesh)
    position_error, normal_error = compare(group, mesh, positions, normals)
    size = float(np.ptp(positions[0, :, :3], axis=0).max())
    assert np.abs(positions[1] - positions[0]).max() > 0.3 * size       # target 0 moves vertices
    assert np.abs(positions[2] - positions[0]).max() > 0.3 * size       # so does target 1
    assert np.abs(normals[2] - normals[0]).max() > 0.1                  # and turns normals
    assert np.array_equal(positions[4], positions[0])                   # NaN: default weights 0
    assert position_error < POSITION_TOLERANCE, position_error
    assert normal_error < NORMAL_TOLERANCE, normal_error


# --- the real renderer


def _frame(window, viewer, renderer, weights=None):
    """One frame of the viewer, the characters' morph weights overwritten
    after the step when given; RGB (H, W, 3) int."""
    import pyglet
    viewer.step_once(0.0)
    group = next(iter(viewer.world.store))
    if weights is not None:
        group.weights[:] = weights
    window.switch_to()
    renderer.draw(*SIZE, "", "")
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", SIZE[0] * 4)
    return np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 4)[..., :3].astype(int)


def _projected_box(viewer, mesh, weights):
    """(x0, x1, y0, y1) framebuffer pixels of the CPU-morphed vertices (rigid mesh)."""
    from game.ui import camera_math
    from systems.render.meshes import instance_matrices
    group = next(iter(viewer.world.store))
    positions, _ = morph_cpu(mesh, weights)
    rigid = instance_matrices(group, mesh, False)[0, 0].astype(np.float64)
    world = positions @ rigid[:3, :3].T + rigid[:3, 3]
    matrix = camera_math.projection_matrix(viewer.camera, SIZE[0] / SIZE[1]) @ camera_math.view_matrix(viewer.camera)
    pixels = camera_math.project(matrix, world, *SIZE)
    return pixels[:, 0].min(), pixels[:, 0].max(), pixels[:, 1].min(), pixels[:, 1].max()


def _drawn_box(image):
    ys, xs = np.nonzero(~background_mask(image))
    return xs.min(), xs.max(), ys.min(), ys.max()


def test_rendered_morph_cube_changes_where_the_morph_moves_it(window, models):
    """AnimatedMorphCube drawn by the real renderer at weights (0, 0) and
    (1, 0): the pictures differ, and each drawn cube fills the box of its
    CPU-morphed vertices' projections (to 2 pixels)."""
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(os.path.join(models, MORPH_CUBE), synchronous=True)
    try:
        viewer.playback().playing = False
        for name in ("joints", "bones", "grid", "hud"):
            setattr(viewer.overlays, name, False)
        renderer = RenderSystem(viewer.world.store)
        mesh = viewer.model.meshes[0]
        rest = _frame(window, viewer, renderer, [0.0, 0.0])
        thin = _frame(window, viewer, renderer, [1.0, 0.0])
        assert renderer.meshes.morph_weights.size == (1, 1)      # one weight, one character
        changed = np.any(rest != thin, axis=-1)
        assert changed.sum() > 500, changed.sum()
        for image, weights in ((rest, [0.0, 0.0]), (thin, [1.0, 0.0])):
            expected = np.array(_projected_box(viewer, mesh, weights))
            assert np.abs(np.array(_drawn_box(image)) - expected).max() <= 2, (_drawn_box(image), expected)
        ys, xs = np.nonzero(changed)                            # inside the rest cube's box
        x0, x1, y0, y1 = _projected_box(viewer, mesh, [0.0, 0.0])
        assert xs.min() >= x0 - 2 and xs.max() <= x1 + 2 and ys.min() >= y0 - 2 and ys.max() <= y1 + 2
    finally:
        viewer.close()


def test_meshes_without_targets_use_the_program_without_morph_code(window):
    """animation_with_skeleton.fbx (no targets): no deltas texture, no
    weights uploaded, and the program it is drawn with has no morph code."""
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(FBX, synchronous=True, crowd=3)
    try:
        renderer = RenderSystem(viewer.world.store)
        image = _frame(window, viewer, renderer)
        assert (~background_mask(image)).sum() > 500
        look = renderer.mesh_looks.get(next(iter(viewer.world.store)))
        assert look.meshes and all(buffer.morph is None for _, buffer, _ in look.meshes)
        assert renderer.meshes.morph_weights.size == (0, 0)
        assert not any(name.startswith("morph") for name in renderer.meshes.program.uniforms)
        assert "morph_count" in renderer.meshes.morph_program.uniforms
    finally:
        viewer.close()
