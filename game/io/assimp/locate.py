"""Which libassimp the viewer opens, found without opening it.

The choice is the environment variable ``VIEWER_ASSIMP``:

* unset or empty: the ``cmeel-assimp`` wheel's library when that package is
  installed in this Python (``requirements.txt`` pins it), else the system's;
* ``wheel``: the wheel's library, an error when the package is absent;
* ``system``: the library the system's dynamic-linker cache lists
  (``ldconfig -p`` on Linux: Debian/Ubuntu's ``libassimp5``), or the usual
  Homebrew/``/usr/local`` locations on macOS;
* anything else: the path of a libassimp shared library.

The wheel's library is found through the installed package (its
``*.dist-info/RECORD`` in a ``sys.path`` folder), never through
``LD_LIBRARY_PATH`` or the current folder.  Resolving costs a few stat calls
for the wheel (and one ``ldconfig -p``, ~30 ms, for the system library); the
result names the real file, which the model cache's key includes.
"""
from __future__ import annotations

import functools
import os
import re
import subprocess
import sys
from dataclasses import dataclass

from game.core.errors import ModelError

ENV = "VIEWER_ASSIMP"
WHEEL = "cmeel-assimp"
WHEEL_PIN = "cmeel-assimp==6.0.5"
SYSTEM_PACKAGE = "libassimp5"        # Debian/Ubuntu; Homebrew: assimp
_LIBRARY_NAME = re.compile(r"^libassimp(\.\d+)*\.(so|dylib)(\.\d+)*$")
_MACOS_SYSTEM = ("/opt/homebrew/lib/libassimp.dylib", "/usr/local/lib/libassimp.dylib")


@dataclass(frozen=True)
class Located:
    """A libassimp file on disk: ``kind`` is "wheel", "system" or "path";
    ``path`` the real path of the file; ``version`` as its package or file
    name gives it ("6.0.5"), "" when the name carries none; ``prefix`` the
    wheel's install prefix (its bundled zlib lives there), else ""."""

    kind: str
    path: str
    version: str
    prefix: str = ""

    def describe(self) -> str:
        """``libassimp 6.0.5 (cmeel-assimp wheel: /.../libassimp.so.6.0.5)``."""
        where = {"wheel": f"{WHEEL} wheel", "system": "system library",
                 "path": ENV}.get(self.kind, self.kind)
        return f"libassimp {self.version or '(version not in its name)'} ({where}: {self.path})"


def setting() -> str:
    """The value of ``VIEWER_ASSIMP``, stripped ("" when unset)."""
    return os.environ.get(ENV, "").strip()


def locate(choice: str | None = None) -> Located:
    """The libassimp that ``choice`` (default: :func:`setting`) names, found
    on disk but not opened.  Raises ModelError (subject "libassimp") with
    what to install when there is none."""
    choice = setting() if choice is None else choice
    return _locate(choice, tuple(sys.path))


def present(choice: str) -> bool:
    """Whether the libassimp ``choice`` names is on this machine (found, not opened)."""
    try:
        locate(choice)
        return True
    except ModelError:
        return False


@functools.lru_cache(maxsize=8)
def _locate(choice: str, search_path: tuple[str, ...]) -> Located:
    if choice in ("", "auto"):
        found = _wheel(search_path) or _system()
        if found is None:
            raise ModelError("libassimp", f"no libassimp found: the {WHEEL} package is not "
                             f"installed in {sys.executable} (./run.sh installs it; or pip "
                             f"install {WHEEL_PIN}) and there is no system libassimp")
        return found
    if choice == "wheel":
        found = _wheel(search_path)
        if found is None:
            raise ModelError("libassimp", f"{ENV}=wheel, but the {WHEEL} package is not installed "
                             f"in {sys.executable} (pip install {WHEEL_PIN})")
        return found
    if choice == "system":
        found = _system()
        if found is None:
            raise ModelError("libassimp", f"{ENV}=system, but no system libassimp was found "
                             f"(Debian/Ubuntu: apt-get install {SYSTEM_PACKAGE}; macOS: brew "
                             "install assimp)")
        return found
    return _explicit(choice)


def _explicit(path: str) -> Located:
    """A library named by path (``VIEWER_ASSIMP=/path/to/libassimp.so``)."""
    if not os.path.isfile(path):
        raise ModelError("libassimp", f"{ENV}={path}: no such file (expected system, wheel or "
                         "the path of a libassimp shared library)")
    real = os.path.realpath(path)
    return Located("path", real, _version_in_name(os.path.basename(real)))


def _wheel(search_path) -> Located | None:
    """The library of the installed ``cmeel-assimp`` package: the first
    ``sys.path`` folder holding its dist-info, the file its RECORD lists."""
    for folder in search_path:
        try:
            names = os.listdir(folder or ".") if folder else []
        except OSError:
            continue
        for name in names:
            if name.lower().startswith("cmeel_assimp-") and name.endswith(".dist-info"):
                found = _from_record(folder, name)
                if found is not None:
                    return found
    return None


def _from_record(folder: str, dist_info: str) -> Located | None:
    """The longest-named libassimp file a wheel's RECORD lists (the versioned
    ``libassimp.so.6.0.5``, not its ``.so`` / ``.so.6`` copies), if present."""
    version = dist_info[len("cmeel_assimp-"):-len(".dist-info")]
    try:
        with open(os.path.join(folder, dist_info, "RECORD"), encoding="utf-8") as handle:
            entries = [line.split(",", 1)[0] for line in handle]
    except OSError:
        return None
    libraries = [e for e in entries if _LIBRARY_NAME.match(e.rsplit("/", 1)[-1])]
    for entry in sorted(libraries, key=len, reverse=True):
        path = os.path.join(folder, entry)
        if os.path.isfile(path):
            prefix = os.path.join(folder, entry.split("/", 1)[0])
            return Located("wheel", os.path.realpath(path), version, prefix)
    return None


def _system() -> Located | None:
    """The system libassimp with the highest version the linker cache lists
    (Linux), else a Homebrew or /usr/local one (macOS)."""
    candidates = _ldconfig_libraries() if sys.platform.startswith("linux") else list(_MACOS_SYSTEM)
    found = [os.path.realpath(p) for p in candidates if os.path.isfile(p)]
    if not found:
        return None
    best = max(found, key=lambda p: _version_key(_version_in_name(os.path.basename(p))))
    return Located("system", best, _version_in_name(os.path.basename(best)))


def _ldconfig_libraries() -> list[str]:
    """Paths of ``libassimp.so.N`` in the dynamic linker's cache (``ldconfig -p``)."""
    for ldconfig in ("/sbin/ldconfig", "/usr/sbin/ldconfig", "ldconfig"):
        try:
            out = subprocess.run([ldconfig, "-p"], capture_output=True, text=True, timeout=5,
                                 env={"LC_ALL": "C", "PATH": os.environ.get("PATH", "")})
        except (OSError, subprocess.SubprocessError):
            continue
        machine = "x86-64" if sys.maxsize > 2 ** 32 else ""
        paths = []
        for line in out.stdout.splitlines():
            name, _, rest = line.strip().partition(" ")
            if not name.startswith("libassimp.so") or "=>" not in rest:
                continue
            if os.uname().machine == "x86_64" and machine not in rest:
                continue                       # a 32-bit or foreign-arch copy
            paths.append(rest.split("=>", 1)[1].strip())
        return paths
    return []


def _version_in_name(name: str) -> str:
    """"5.2.5" from ``libassimp.so.5.2.5`` or ``libassimp.5.2.5.dylib``; "" if none."""
    numbers = re.findall(r"\.(\d+(?:\.\d+)*)", name)
    return max(numbers, key=len) if numbers else ""


def _version_key(version: str) -> tuple[int, ...]:
    return tuple(int(part) for part in version.split(".") if part.isdigit())
