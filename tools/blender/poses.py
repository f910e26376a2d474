"""Run inside Blender: world positions of every pose bone's head of the
first armature of a glTF file, at given times (seconds).

    blender -b --python tools/blender/poses.py -- FILE.glb '[0.0, 0.5]' OUT.json

Writes ``{"fps", "action", "frames", "joints": {bone: [[x, y, z] per time]}}`` in
Blender's axes (Z up; the glTF importer turns glTF's Y up into Z up:
Blender (x, y, z) = glTF (x, -z, y)).  Checked with Debian's Blender 3.4.
"""
import json
import sys

# Debian's Blender 3.4 would take a newer numpy from /usr/local, and its glTF
# importer still uses numpy.bool (removed in numpy 1.24, which Debian ships)
sys.path = [p for p in sys.path if "/usr/local/lib/python3" not in p]
import numpy  # noqa: E402
numpy.bool = bool

import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
path, times, out = argv[0], json.loads(argv[1]), argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
scene = bpy.context.scene
fps = scene.render.fps / scene.render.fps_base
armature = next(o for o in scene.objects if o.type == "ARMATURE")
action = armature.animation_data.action if armature.animation_data else None
result = {"fps": fps, "action": action.name if action else None,
          "frames": list(action.frame_range) if action else None, "joints": {}}
for t in times:
    frame = t * fps
    scene.frame_set(int(frame), subframe=frame - int(frame))
    for bone in armature.pose.bones:
        p = armature.matrix_world @ bone.head
        result["joints"].setdefault(bone.name, []).append([p.x, p.y, p.z])
with open(out, "w") as handle:
    json.dump(result, handle)
