"""Export MODEL to glTF, open it in Blender (tools/blender/poses.py) and
compare its bones' world positions with the viewer's at key times:

    .venv/bin/python tools/blender/compare.py MODEL [MODEL ...]

Needs the ``blender`` command (Debian: apt-get install blender python3-numpy).
Prints per model the bones matched and the largest difference over the
skeleton size.  Blender turns quaternion keys into per-component curves,
so it is compared at key times only.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(os.path.dirname(HERE)))

from game.analysis.pose_export import export_poses  # noqa: E402
from game.io.export.gltf import export_gltf  # noqa: E402
from game.io.load import load_model  # noqa: E402


def compare(path: str, folder: str) -> str:
    model = load_model(path)
    model.source = path
    out = os.path.join(folder, os.path.basename(path) + ".glb")
    export_gltf(model, out)
    clip = model.clips[0]
    keys = np.unique(clip.rotation.times)
    keys = keys[keys <= clip.duration]
    times = [float(t) for t in keys[np.linspace(0, len(keys) - 1, min(6, len(keys))).astype(int)]]
    report = os.path.join(folder, "blender.json")
    subprocess.run(["blender", "-b", "--python", os.path.join(HERE, "poses.py"), "--", out,
                    json.dumps(times), report], check=True, capture_output=True, timeout=600)
    with open(report) as handle:
        blender = json.load(handle)
    ours = export_poses(model, 0, times)
    names = [n for n in ours["joints"] if n in blender["joints"]]
    mine = np.array(ours["world_positions"])[:, [ours["joints"].index(n) for n in names]]
    theirs = np.array([blender["joints"][n] for n in names]).swapaxes(0, 1)
    theirs = np.stack([theirs[..., 0], theirs[..., 2], -theirs[..., 1]], axis=-1)     # Z up -> Y up
    size = float(np.linalg.norm(np.ptp(mine.reshape(-1, 3), axis=0)))
    error = float(np.linalg.norm(mine - theirs, axis=-1).max()) / size
    return (f"{os.path.basename(path)}: Blender action {blender['action']!r}, frames {blender['frames']}, "
            f"{len(names)} of {len(ours['joints'])} joints are bones, largest difference {error:.2e} "
            f"of the skeleton size at {len(times)} key times")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as folder:
        for model_path in sys.argv[1:]:
            print(compare(model_path, folder))
