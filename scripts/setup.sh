#!/usr/bin/env bash
# First-run set-up, called by ./run.sh and ./test.sh; quick when all is in place.
#   scripts/setup.sh          system library + virtual environment for the viewer
#   scripts/setup.sh --test   also the real test models (assimp-testmodels),
#                             Mesa's EGL + software OpenGL for offscreen rendering
#                             and Xvfb (the real window's tests)
# System packages come from apt-get: directly as root, else through sudo, else
# a one-line message naming what to install.  Python packages are pinned in
# requirements.txt and installed into .venv/ (re-installed when that file changes).
# Each step says what it installs and shows apt-get's and pip's own progress.
set -euo pipefail
cd "$(dirname "$0")/.."

# the model importer, OpenGL and fonts for the window and --screenshot
packages=(libassimp5 libgl1 libegl1 libfontconfig1 fonts-dejavu-core)
if [[ "${1:-}" == "--test" ]]; then
    # real test models; Mesa's EGL and software OpenGL for the offscreen render tests
    packages+=(assimp-testmodels libegl-mesa0 libgl1-mesa-dri)
    # a virtual display for the real window's drag-and-drop test (tests/app/test_xdnd.py)
    command -v Xvfb >/dev/null 2>&1 || packages+=(xvfb)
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
            say "missing system packages; please install them: apt-get install ${want[*]}"
            exit 1
        fi
    fi
    if ! command -v apt-get >/dev/null 2>&1; then
        say "missing system packages and no apt-get here; please install: ${want[*]}"
        exit 1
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

needed=($(missing_packages "${packages[@]}"))
if ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
    needed+=(python3-venv)
fi
apt_install "${needed[@]}"

stamp=.venv/.requirements.sha256
want_hash=$(sha256sum requirements.txt | cut -d' ' -f1)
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
    test_hash=$(cat requirements.txt requirements-test.txt | sha256sum | cut -d' ' -f1)
    if [[ "$(cat "$test_stamp" 2>/dev/null)" != "$test_hash" ]]; then
        say "installing the test packages (pinned in requirements-test.txt)"
        .venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements-test.txt
        echo "$test_hash" > "$test_stamp"
    fi
fi
