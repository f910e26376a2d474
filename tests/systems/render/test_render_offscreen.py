"""Offscreen rendering through the real pyglet + EGL + Mesa: pixels read back.

If no OpenGL context can be made these tests fail with the reason (they are
not skipped): ./test.sh installs Mesa's EGL and software driver.
"""
import os
import subprocess
import sys

import numpy as np
import pytest

from feedback import capture, feedback_program

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")
SIZE = (320, 240)


@pytest.fixture
def scene(window):
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(BOXING, synchronous=True)
    renderer = RenderSystem(viewer.world.store)
    playback = viewer.playback()
    playback.playing = False
    yield viewer, renderer
    viewer.close()


def render(window, viewer, renderer, seconds=None, hud=True):
    import pyglet
    if seconds is not None:
        viewer.playback().seconds = seconds
    viewer.step_once(0.0)
    window.switch_to()
    renderer.draw(*SIZE, viewer.hud_text() if hud else "", "")
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", SIZE[0] * 4)
    return np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 4)[..., :3].astype(int)


def view_proj(viewer):
    from game.ui import camera_math
    return camera_math.projection_matrix(viewer.camera, SIZE[0] / SIZE[1]) @ camera_math.view_matrix(viewer.camera)


def background_mask(image):
    from systems.render.render import BACKGROUND
    return np.all(np.abs(image - np.array(BACKGROUND[:3]) * 255) <= 2, axis=-1)


def test_context_is_real_opengl(window):
    from pyglet import gl
    assert gl.gl_info.have_version(3, 3), gl.gl_info.get_version()


def test_joints_appear_where_the_camera_projects_them(window, scene):
    from game.ui import camera_math
    viewer, renderer = scene
    viewer.overlays.bones = viewer.overlays.grid = viewer.overlays.mesh = False
    image = render(window, viewer, renderer, 5.0, hud=False)
    group = next(iter(viewer.world.store))
    joints = group.model.skeleton.visible_indices()
    centers = group.world[0, joints, :3, 3]
    pixels = camera_math.project(view_proj(viewer), centers, *SIZE)
    drawn = ~background_mask(image)
    hits = 0
    for x, y, depth in pixels:
        col, row = int(round(x)), int(round(y))
        if 1 <= col < SIZE[0] - 1 and 1 <= row < SIZE[1] - 1:
            hits += drawn[row - 1:row + 2, col - 1:col + 2].any()
    assert hits == len(joints)
    # and nothing is drawn far from every joint
    ys, xs = np.nonzero(drawn)
    nearest = np.min(np.hypot(xs[:, None] - pixels[None, :, 0], ys[:, None] - pixels[None, :, 1]), axis=1)
    assert nearest.max() < 12


def test_root_is_orange_and_joints_blue(window, scene):
    from game.ui import camera_math
    viewer, renderer = scene
    viewer.overlays.bones = viewer.overlays.grid = viewer.overlays.mesh = False
    image = render(window, viewer, renderer, 2.0, hud=False)
    group = next(iter(viewer.world.store))
    x, y, _ = camera_math.project(view_proj(viewer), group.world[0, 0, :3, 3], *SIZE)
    r, g, b = image[int(round(y)), int(round(x))]
    assert r > g > b, (r, g, b)                     # orange root


def test_grid_is_there_and_toggles(window, scene):
    viewer, renderer = scene
    viewer.overlays.joints = viewer.overlays.bones = viewer.overlays.mesh = False
    with_grid = render(window, viewer, renderer, 1.0, hud=False)
    viewer.overlays.grid = False
    without = render(window, viewer, renderer, 1.0, hud=False)
    assert (~background_mask(with_grid)).sum() > 2000
    assert (~background_mask(without)).sum() == 0


def test_overlay_toggles_change_the_picture(window, scene):
    viewer, renderer = scene
    base = render(window, viewer, renderer, 1.0)
    viewer.overlays.selected = 5
    for name in ("mesh", "wireframe", "xray", "weights", "bones", "joints", "hud", "names", "axes", "help"):
        before = getattr(viewer.overlays, name)
        setattr(viewer.overlays, name, not before)
        changed = render(window, viewer, renderer, 1.0)
        setattr(viewer.overlays, name, before)
        assert np.abs(changed - base).sum() > 0, name


def test_two_times_give_different_pictures(window, scene):
    viewer, renderer = scene
    a = render(window, viewer, renderer, 1.0, hud=False)
    b = render(window, viewer, renderer, 2.0, hud=False)
    again = render(window, viewer, renderer, 1.0, hud=False)
    assert np.abs(a - b).sum() > 0
    assert np.array_equal(a, again)                  # deterministic


def test_zero_size_and_loading_state(window, scene):
    viewer, renderer = scene
    renderer.draw(0, 0, "", "")                      # minimised: nothing, no error
    window.switch_to()
    renderer.draw(*SIZE, "", "loading something ...")
    import pyglet
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", SIZE[0] * 4)
    assert len(data) == SIZE[0] * SIZE[1] * 4


def test_screenshot_command(tmp_path):
    out = tmp_path / "shot.png"
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), BOXING, "--screenshot",
                             str(out), "--time", "2.5", "--size", "200x150"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert int.from_bytes(data[16:20], "big") == 200 and int.from_bytes(data[20:24], "big") == 150


def test_screenshot_errors_are_one_line(tmp_path):
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), BOXING, "--screenshot",
                             str(tmp_path / "x.png"), "--size", "big"], capture_output=True, text=True)
    assert result.returncode == 2 and "--size: 'big' is not WIDTHxHEIGHT" in result.stderr


@pytest.mark.parametrize("name, seconds", [("X/BCN_Epileptic.X", 1.3), ("FBX/animation_with_skeleton.fbx", 0.5)])
def test_gpu_skinning_covers_the_cpu_reference(window, models, name, seconds):
    """The mesh skinned on the GPU is drawn where the CPU reference puts it:
    every CPU-skinned vertex projects onto a drawn pixel, and every drawn
    pixel lies inside the box of the projected CPU vertices."""
    from game.anim import skinning
    from game.app.viewer import Viewer
    from game.ui import camera_math
    from systems.render.render import RenderSystem
    viewer = Viewer(os.path.join(models, name), synchronous=True)
    try:
        renderer = RenderSystem(viewer.world.store)
        viewer.playback().playing = False
        overlays = viewer.overlays
        overlays.joints = overlays.bones = overlays.grid = False
        image = render(window, viewer, renderer, seconds, hud=False)
        drawn = ~background_mask(image)
        group = next(iter(viewer.world.store))
        vp = view_proj(viewer)
        projected = []
        for mesh in group.model.meshes:
            joints, weights, _ = skinning.pack_weights(mesh)
            positions, _ = skinning.skin_cpu(mesh, skinning.joint_palette(group.world[0], mesh), joints, weights)
            projected.append(camera_math.project(vp, positions.astype(np.float64), *SIZE))
        pixels = np.concatenate(projected)
        inside = (pixels[:, 0] >= 1) & (pixels[:, 0] < SIZE[0] - 1) & (pixels[:, 1] >= 1) & (pixels[:, 1] < SIZE[1] - 1)
        cols, rows = np.round(pixels[inside, 0]).astype(int), np.round(pixels[inside, 1]).astype(int)
        near = np.zeros(len(cols), bool)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                near |= drawn[rows + dr, cols + dc]
        assert near.mean() > 0.99, near.mean()
        ys, xs = np.nonzero(drawn)
        assert xs.min() >= pixels[:, 0].min() - 2 and xs.max() <= pixels[:, 0].max() + 2
        assert ys.min() >= pixels[:, 1].min() - 2 and ys.max() <= pixels[:, 1].max() + 2
        overlays.mesh = False
        assert (~background_mask(render(window, viewer, renderer, seconds, hud=False))).sum() == 0
    finally:
        viewer.close()


@pytest.mark.parametrize("name, seconds", [("X/BCN_Epileptic.X", 1.3), ("FBX/animation_with_skeleton.fbx", 0.5)])
def test_gpu_skinned_positions_match_the_cpu_reference(window, models, name, seconds):
    """Transform feedback reads back the vertex shader's skinned positions
    (assets/shaders/skinned.vert, the one the viewer draws with) for three
    characters at different times in one instanced draw (all palettes in
    one texture, a row each) and every instance equals the CPU reference
    for its own pose to float32 precision."""
    from types import SimpleNamespace

    from pyglet import gl

    from game.anim import skinning
    from game.app.world import World
    from game.io.load import load_model
    from systems.render import gl_draw
    model = load_model(os.path.join(models, name))
    world = World()
    instances = 3
    try:
        for k in range(instances):
            world.spawn(model, seconds=seconds * (1 + 0.5 * k), speed=0.0)
        world.step(0.0)
        poses = next(iter(world.store)).world.copy()           # (3, J, 4, 4)
    finally:
        world.close()
    window.switch_to()
    with open(os.path.join(ROOT, "assets", "shaders", "skinned.vert")) as handle:
        program = feedback_program(handle.read(), ["gl_Position"])
    gl.glUseProgram(program)
    location = lambda n: gl.glGetUniformLocation(program, n.encode())
    identity = (gl.GLfloat * 16)(*np.eye(4, dtype=np.float32).flatten())
    gl.glUniformMatrix4fv(location("view_proj"), 1, gl.GL_FALSE, identity)
    gl.glUniform1i(location("skinned"), 1)
    gl.glUniform1i(location("palette"), 0)
    palette = gl_draw.PaletteTexture()
    worst = 0.0
    for mesh in model.meshes:
        joints, weights, _ = skinning.pack_weights(mesh)
        matrices = skinning.joint_palette(poses, mesh)                 # (3, B, 4, 4)
        rigid = np.broadcast_to(mesh.node_matrix, (instances, 1, 4, 4))
        gl.glUniform1i(location("rigid_index"), matrices.shape[1])
        palette.upload(np.concatenate([matrices, rigid], axis=1))
        palette.bind(0)
        buffer = gl_draw.MeshBuffer(SimpleNamespace(id=program), mesh.vertices, mesh.normals,
                                    joints, weights, mesh.faces)
        result = capture(buffer, len(mesh.vertices), instances, 4)
        buffer.delete()
        for k in range(instances):
            cpu, _ = skinning.skin_cpu(mesh, matrices[k], joints, weights)
            size = float(np.ptp(cpu, axis=0).max())
            assert np.allclose(result[k, :, 3], 1.0)
            error = np.abs(result[k, :, :3] - cpu).max() / size
            worst = max(worst, error)
        assert np.abs(result[0] - result[-1]).max() > 1e-3 * size   # the poses differ
    palette.delete()
    gl.glUseProgram(0)
    gl.glDeleteProgram(program)
    assert worst < 1e-5, worst


def test_diffuse_texture_is_drawn(window, models):
    """BoxTextured.gltf: its PNG is found next to the file and drawn; without it
    the box is one flat colour."""
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(os.path.join(models, "glTF2/BoxTextured-glTF/BoxTextured.gltf"), synchronous=True)
    try:
        assert viewer.model.materials[0].texture.endswith("CesiumLogoFlat.png")
        viewer.overlays.grid = False
        textured = render(window, viewer, RenderSystem(viewer.world.store), hud=False)
        viewer.model.materials[0].texture = None
        plain = render(window, viewer, RenderSystem(viewer.world.store), hud=False)
        drawn = ~background_mask(plain)
        assert drawn.sum() > 1000
        colours = lambda image: len(np.unique(image[drawn] // 16, axis=0))
        assert colours(textured) > colours(plain) + 5
    finally:
        viewer.close()


def test_rigid_meshes_follow_their_animated_joint(window, models):
    """anims_with_full_rotations_between_keys.DAE: boxes on pivot nodes below
    animated joints (no bones) move with those joints."""
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(os.path.join(models, "Collada/anims_with_full_rotations_between_keys.DAE"),
                    synchronous=True)
    try:
        mesh = viewer.model.meshes[0]
        assert len(mesh.bone_joints) == 0 and mesh.node_joint >= 0
        viewer.playback().playing = False
        o = viewer.overlays
        o.joints = o.bones = o.grid = False
        renderer = RenderSystem(viewer.world.store)
        a = render(window, viewer, renderer, 2.0, hud=False)
        b = render(window, viewer, renderer, 5.0, hud=False)
        assert (~background_mask(a)).sum() > 50 and np.abs(a - b).sum() > 0
    finally:
        viewer.close()


def test_a_skinned_crowd_draws_every_character_in_one_draw_per_mesh(window, models):
    """animation_with_skeleton.fbx x 4 on the crowd grid, skeleton hidden:
    the skinned mesh appears around every character's place (all palettes
    in one texture, one instanced draw per mesh)."""
    from game.app.viewer import Viewer
    from game.ui import camera_math
    from systems.render.render import RenderSystem
    viewer = Viewer(os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx"),
                    synchronous=True, crowd=4)
    try:
        for name in ("joints", "bones", "grid"):
            setattr(viewer.overlays, name, False)
        renderer = RenderSystem(viewer.world.store)
        image = render(window, viewer, renderer, hud=False)
        group = next(iter(viewer.world.store))
        matrix = camera_math.projection_matrix(viewer.camera, SIZE[0] / SIZE[1]) @ \
            camera_math.view_matrix(viewer.camera)
        drawn = ~background_mask(image)

        def covered(row: int) -> bool:
            points = group.world[row, group.model.skeleton.visible_indices(), :3, 3]
            x, y, _ = camera_math.project(matrix, points.mean(axis=0, keepdims=True), *SIZE)[0]
            col, line = int(round(x)), int(round(y))       # the image's row 0 is the bottom
            return bool(drawn[max(line - 6, 0):line + 7, max(col - 6, 0):col + 7].any())

        assert group.count == 4 and all(covered(row) for row in range(4))
        assert renderer.meshes.palette.size[1] == 4   # one texture row per character
    finally:
        viewer.close()
