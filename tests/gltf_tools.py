"""The glTF test tools of tools/gltf (Node.js), called from the tests.

    import gltf_tools
    report = gltf_tools.validate(path)             # the Khronos glTF-Validator
    poses = gltf_tools.three_poses(path, [0.0, 0.5])   # world poses as three.js computes them

:func:`validate` runs ``node tools/gltf/validate.mjs FILE`` and returns its
JSON line: ``{"file", "errors", "warnings", "infos", "hints", "truncated",
"messages": [{"code", "message", "pointer", "severity"}]}`` (severity as the
validator gives it: 0 error, 1 warning, 2 info, 3 hint; at most 50 messages,
errors first).  :func:`three_poses` runs ``node tools/gltf/three_poses.mjs
FILE --times ...`` and returns its JSON object (the format is described at
the top of that script): ``{"file", "nodes", "rest", "clips": {clip:
{"index", "duration", "times", "joints", "rotations", "skinned"}}}``.

Node.js 18 or newer and the npm packages of tools/gltf (``npm ci`` there;
``scripts/setup.sh --test``, which ./test.sh runs, does both) are needed:
without them :func:`require_node` (which both call) raises
:class:`GltfToolsMissing` naming what to install, so the tests that need the
tools fail with that message instead of being skipped.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOOLS = os.path.join(ROOT, "tools", "gltf")
VALIDATE = os.path.join(TOOLS, "validate.mjs")
THREE_POSES = os.path.join(TOOLS, "three_poses.mjs")
PACKAGES = ("gltf-validator", "three")
MIN_NODE = 18
ENV = "VIEWER_NODE"                 # another node executable than the one on PATH

VERSION_TIMEOUT = 20.0              # seconds
VALIDATE_TIMEOUT = 120.0
POSES_TIMEOUT = 300.0

INSTALL = ("./test.sh installs them (scripts/setup.sh --test); by hand: apt-get install nodejs npm "
           "(Node.js 18 or newer), then cd tools/gltf && npm ci")


class GltfToolsMissing(RuntimeError):
    """Node.js or the packages of tools/gltf are not installed."""


class GltfToolFailed(RuntimeError):
    """A tool of tools/gltf ended with an unexpected status."""


def require_node() -> str:
    """The node executable, once Node.js (18+) and the packages of tools/gltf are
    checked; raises :class:`GltfToolsMissing` naming what to install."""
    node = os.environ.get(ENV) or shutil.which("node") or shutil.which("nodejs")
    if not node:
        raise GltfToolsMissing(f"Node.js is not installed (no `node` on PATH): the glTF tests run "
                               f"the Khronos glTF-Validator and three.js with it. {INSTALL}")
    try:
        done = subprocess.run([node, "--version"], capture_output=True, text=True,
                              timeout=VERSION_TIMEOUT, check=False)
    except (OSError, subprocess.SubprocessError) as exc:
        raise GltfToolsMissing(f"{node} does not run ({exc}). {INSTALL}") from exc
    version = done.stdout.strip()
    try:
        major = int(version.lstrip("v").split(".")[0])
    except ValueError:
        major = 0
    if done.returncode != 0 or major < MIN_NODE:
        raise GltfToolsMissing(f"Node.js {MIN_NODE} or newer is needed, {node} is "
                               f"{version or 'unknown'!r}. {INSTALL}")
    for package in PACKAGES:
        if not os.path.isfile(os.path.join(TOOLS, "node_modules", package, "package.json")):
            raise GltfToolsMissing(f"the npm package {package} is not installed in "
                                   f"{os.path.relpath(TOOLS, ROOT)}/node_modules. {INSTALL}")
    return node


def run_tool(script: str, args: list[str], timeout: float) -> subprocess.CompletedProcess:
    """``node script args...``: its completed process (text stdout and stderr), any status."""
    node = require_node()
    try:
        return subprocess.run([node, script, *args], capture_output=True, text=True,
                              timeout=timeout, check=False, cwd=TOOLS)
    except subprocess.TimeoutExpired as exc:
        raise GltfToolFailed(f"{os.path.basename(script)} {' '.join(args)} took more than "
                             f"{timeout:.0f} s") from exc


def _failed(done: subprocess.CompletedProcess, script: str, path: str) -> GltfToolFailed:
    return GltfToolFailed(f"{os.path.basename(script)} {path}: exit status {done.returncode}: "
                          f"{done.stderr.strip()[-2000:] or done.stdout.strip()[-2000:]}")


def validate(path: str) -> dict:
    """The glTF-Validator's report on ``path`` (.glb or .gltf), as the dict of
    validate.mjs; raises :class:`GltfToolFailed` when the file cannot be read."""
    path = os.path.abspath(path)
    done = run_tool(VALIDATE, [path], VALIDATE_TIMEOUT)
    if done.returncode not in (0, 1):
        raise _failed(done, VALIDATE, path)
    report = json.loads(done.stdout.splitlines()[0])
    if (report["errors"] > 0) != (done.returncode == 1):
        raise GltfToolFailed(f"validate.mjs {path}: exit status {done.returncode} with "
                             f"{report['errors']} errors")
    return report


def three_poses(path: str, times, clip: str | None = None, vertices: bool = True) -> dict:
    """World poses of ``path`` at ``times`` (seconds) as three.js computes them:
    the JSON object of three_poses.mjs (every clip, or ``clip`` only; without
    ``"skinned"`` when ``vertices`` is false)."""
    path = os.path.abspath(path)
    args = [path, "--times", ",".join(repr(float(t)) for t in times)]
    if clip is not None:
        args += ["--clip", clip]
    if not vertices:
        args.append("--no-vertices")
    done = run_tool(THREE_POSES, args, POSES_TIMEOUT)
    if done.returncode != 0:
        raise _failed(done, THREE_POSES, path)
    return json.loads(done.stdout)
