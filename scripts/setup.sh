#!/usr/bin/env bash
# First-run set-up, called by ./run.sh and ./test.sh; quick when all is in place.
#   scripts/setup.sh          the virtual environment for the viewer (.venv/: the
#                             pinned Python packages, libassimp 6.0.5 among them from
#                             the cmeel-assimp wheel: no root needed), and on
#                             Debian/Ubuntu a check that OpenGL, EGL and fonts are there
#   scripts/setup.sh --test   also the real test models (assimp-testmodels), the
#                             system libassimp5 (the loader tests run on both
#                             libraries), Mesa's EGL + software OpenGL for offscreen
#                             rendering and Xvfb (the real window's tests), and Node.js
#                             + npm with the glTF tools of tools/gltf (npm ci)
# Missing system packages come from apt-get: directly as root, else through sudo;
# without either (or on another system) the step says what to install and goes on.
# Python packages are pinned in requirements.txt and installed into .venv/
# (re-installed when that file changes).  Each step shows apt-get's and pip's progress.
set -euo pipefail
cd "$(dirname "$0")/.."

# OpenGL, EGL and fonts for the window and --screenshot (the importer comes from pip)
packages=(libgl1 libegl1 libfontconfig1 fonts-dejavu-core)
if [[ "${1:-}" == "--test" ]]; then
    # real test models; the system libassimp (tests run on it beside the wheel's);
    # Mesa's EGL and software OpenGL for the offscreen render tests
    packages+=(assimp-testmodels libassimp5 libegl-mesa0 libgl1-mesa-dri)
    # a virtual display for the real window's drag-and-drop test (tests/app/test_xdnd.py)
    command -v Xvfb >/dev/null 2>&1 || packages+=(xvfb)
    # Node.js and npm for the glTF tools of the export tests (tools/gltf: glTF-Validator, three.js)
    command -v node >/dev/null 2>&1 || packages+=(nodejs)
    command -v npm >/dev/null 2>&1 || packages+=(npm)
fi

say() { echo "setup: $*" >&2; }

find_python() {
    local candidate
    for candidate in "${PYTHON:-}" python3 python3.13 python3.12 python3.11; do
        [[ -n "$candidate" ]] || continue
        if command -v "$candidate" >/dev/null 2>&1 &&
           "$candidate" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
            echo "$candidate"
            return 0
        fi
    done
    return 1
}

missing_packages() {
    local pkg
    for pkg in "$@"; do
        dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || echo "$pkg"
    done
}

apt_install() {
    local want=("$@")
    [[ ${#want[@]} -gt 0 ]] || return 0
    local runner=()
    if [[ $(id -u) -ne 0 ]]; then
        if command -v sudo >/dev/null 2>&1; then
            runner=(sudo)
        else
            say "these system packages are not installed: ${want[*]}; going on without them" \
                "(as root: apt-get install ${want[*]})"
            return 0
        fi
    fi
    if ! command -v apt-get >/dev/null 2>&1; then
        say "these system packages are not installed and there is no apt-get: ${want[*]}"
        return 0
    fi
    say "installing system packages with apt-get: ${want[*]}"
    say "apt-get update (the package lists)"
    "${runner[@]}" apt-get update -q >&2 || true
    if ! DEBIAN_FRONTEND=noninteractive "${runner[@]}" apt-get install -y -q "${want[@]}" >&2; then
        say "apt-get could not install ${want[*]}; please install them and retry"
        exit 1
    fi
}

PY=$(find_python) || { say "Python 3.11 or newer is needed (not found as python3)"; exit 1; }

sha256() { "$PY" -c 'import hashlib, sys; print(hashlib.sha256(b"".join(open(f, "rb").read() for f in sys.argv[1:])).hexdigest())' "$@"; }

if command -v dpkg-query >/dev/null 2>&1; then
    needed=($(missing_packages "${packages[@]}"))
    if ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
        needed+=(python3-venv)
    fi
    apt_install "${needed[@]}"
else
    # not Debian/Ubuntu: the system part is the user's (README, "Other systems")
    if [[ ! -x .venv/bin/python ]]; then
        say "not a Debian/Ubuntu system: OpenGL 3.3, EGL and a font must be installed" \
            "(README, \"Other systems\")"
    fi
    if [[ "${1:-}" == "--test" ]] && [[ -z "${VIEWER_TEST_MODELS:-}" ]]; then
        say "the model tests need assimp's test models: set VIEWER_TEST_MODELS to their folder"
    fi
    if ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
        say "$PY has no venv/ensurepip module; install it and retry"
        exit 1
    fi
fi

stamp=.venv/.requirements.sha256
want_hash=$(sha256 requirements.txt)
if [[ ! -x .venv/bin/python ]] || [[ "$(cat "$stamp" 2>/dev/null)" != "$want_hash" ]]; then
    say "creating the virtual environment in .venv"
    "$PY" -m venv .venv
    say "installing the pinned Python packages of requirements.txt into .venv:" \
        "$(grep -v '^#' requirements.txt | tr '\n' ' ')"
    .venv/bin/python -m pip install --disable-pip-version-check --progress-bar on \
        -r requirements.txt >&2
    echo "$want_hash" > "$stamp"
    say "set-up done; the first window start compiles the kernels in the background" \
        "(numba, ~30 s; the model plays at once meanwhile)"
fi

if [[ "${1:-}" == "--test" ]]; then
    # test-only packages, pinned in requirements-test.txt (python-xlib: the XDND drag source)
    test_stamp=.venv/.requirements-test.sha256
    test_hash=$(sha256 requirements.txt requirements-test.txt)
    if [[ "$(cat "$test_stamp" 2>/dev/null)" != "$test_hash" ]]; then
        say "installing the test packages (pinned in requirements-test.txt)"
        .venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements-test.txt
        echo "$test_hash" > "$test_stamp"
    fi

    # the glTF tools of the export tests: the Khronos glTF-Validator and three.js, pinned in
    # tools/gltf/package-lock.json (re-installed when it changes); without Node.js the tests
    # that need them fail, naming what to install
    node_stamp=tools/gltf/node_modules/.lock.sha256
    node_hash=$(sha256 tools/gltf/package-lock.json)
    if [[ "$(cat "$node_stamp" 2>/dev/null)" != "$node_hash" ]] ||
       [[ ! -d tools/gltf/node_modules/gltf-validator ]] || [[ ! -d tools/gltf/node_modules/three ]]; then
        if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
            say "Node.js and npm are not available: the glTF export tests will fail until they are" \
                "(Debian/Ubuntu: apt-get install nodejs npm; then run ./test.sh again)"
        else
            say "installing the glTF test tools into tools/gltf/node_modules with npm ci" \
                "(pinned in tools/gltf/package-lock.json: gltf-validator, three)"
            if (cd tools/gltf && npm ci --no-audit --no-fund >&2); then
                echo "$node_hash" > "$node_stamp"
            else
                say "npm ci failed in tools/gltf: the glTF export tests will fail until it works" \
                    "(cd tools/gltf && npm ci)"
            fi
        fi
    fi
fi
