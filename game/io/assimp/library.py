"""The opened libassimp: the file :mod:`.locate` found, its version, its
checked layout and the import functions.

Opening (:func:`library`, once per process) loads the shared library by its
full path (no search), reads its version (``aiGetVersionMajor/Minor/Patch``),
refuses a version whose layout this viewer does not know, and then checks
that layout on the real library by importing a tiny generated file
(:mod:`.probe`): a mismatch is one ModelError naming the library, its version
and what differed.  The import worker does this in its warm-up, so a wrong
library is reported before the first model is asked for.

pyassimp's struct definitions (``pyassimp/structs.py``) are loaded on their
own: importing the ``pyassimp`` package would run its own library search
(which looks in the current folder and ``LD_LIBRARY_PATH``) and fail where no
system libassimp is installed.
"""
from __future__ import annotations

import ctypes
import functools
import glob
import importlib.util
import os

from game.core.errors import ModelError
from game.io.assimp import abi, probe
from game.io.assimp.locate import Located, locate

# Import properties every import gets (config.h's AI_CONFIG_* names).  6.0
# reads the Half-Life 1 MDL axis conversion with a default of false although
# its header documents true (assimp PR #5687): asked for explicitly, both 5.2
# and 6.0 turn HL1 models the way assimp chose against the Half-Life editor.
IMPORT_PROPERTIES = {
    "TRANSFORM COORDSYSTEM FOR HS! MODELS": 1,     # AI_CONFIG_IMPORT_MDL_HL1_TRANSFORM_COORD_SYSTEM
}


class Library:
    """One opened libassimp: ``import_file(path_bytes, flags)`` (a pointer to
    an ``aiScene``, NULL on failure; with :data:`IMPORT_PROPERTIES`), ``release_import(scene)``,
    ``error_string()``, ``structs`` (pyassimp's, Bone fixed), ``layout`` and
    ``located`` (which file)."""

    def __init__(self, located: Located):
        self.located = located
        self.dll = _open(located)
        self.structs = pyassimp_structs()
        self.version = self._read_version()
        self.name = f"libassimp {'.'.join(map(str, self.version))} ({located.path})"
        layout = abi.layout_for(self.version)
        if layout is None:
            raise ModelError(self.name, "unknown libassimp version: its struct layout is not "
                             f"known to this viewer (supported: {abi.supported_versions()})")
        self.layout = layout
        self._bind()
        problem = probe.layout_problem(self)
        if problem:
            raise ModelError(self.name, f"its struct layout is not the one this viewer reads "
                             f"for {layout.version[0]}.{layout.version[1]}: {problem}")

    def describe(self) -> str:
        """``libassimp 6.0.5 (cmeel-assimp wheel: /.../libassimp.so.6.0.5)``."""
        version = ".".join(map(str, self.version))
        return Located(self.located.kind, self.located.path, version).describe()

    def error_string(self) -> str:
        msg = self.dll.aiGetErrorString()
        return msg.decode("utf-8", "replace") if msg else "unknown error"

    def _read_version(self) -> tuple[int, int, int]:
        def number(name: str) -> int:
            fn = getattr(self.dll, name, None)
            if fn is None:
                return 0
            fn.restype = ctypes.c_uint
            return int(fn())
        return (number("aiGetVersionMajor"), number("aiGetVersionMinor"),
                number("aiGetVersionPatch"))

    def import_file(self, path: bytes, flags: int):
        """``aiImportFileExWithProperties(path, flags, NULL, the store of
        IMPORT_PROPERTIES)``: a pointer to the ``aiScene`` (NULL on failure)."""
        return self._import(path, flags, None, self._properties)

    def _bind(self) -> None:
        scene_ptr = ctypes.POINTER(self.structs.Scene)
        self._import = self.dll.aiImportFileExWithProperties
        self._import.argtypes = (ctypes.c_char_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p)
        self._import.restype = scene_ptr
        self.dll.aiCreatePropertyStore.restype = ctypes.c_void_p
        self.dll.aiSetImportPropertyInteger.argtypes = (ctypes.c_void_p, ctypes.c_char_p,
                                                        ctypes.c_int)
        self._properties = self.dll.aiCreatePropertyStore()      # kept for the process's life
        for name, value in IMPORT_PROPERTIES.items():
            self.dll.aiSetImportPropertyInteger(self._properties, name.encode(), value)
        self.release_import = self.dll.aiReleaseImport
        self.release_import.argtypes = (scene_ptr,)
        self.release_import.restype = None
        self.dll.aiGetErrorString.restype = ctypes.c_char_p


def _open(located: Located) -> ctypes.CDLL:
    """Load the file by its full path.  A wheel's library whose zlib the
    system lacks gets the wheel's own (cmeel-zlib) loaded first."""
    try:
        return ctypes.CDLL(located.path)
    except OSError as first:
        if located.kind == "wheel" and _preload_bundled_zlib(located.prefix):
            try:
                return ctypes.CDLL(located.path)
            except OSError:
                pass
        raise ModelError(f"libassimp ({located.path})", f"cannot be opened: {first}") from first


def _preload_bundled_zlib(prefix: str) -> bool:
    """Load the zlib installed beside the wheel's prefix (``cmeel-zlib``), globally."""
    for path in sorted(glob.glob(os.path.join(prefix, "lib*", "libz.so*")) +
                       glob.glob(os.path.join(prefix, "lib*", "libz*.dylib"))):
        try:
            ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
            return True
        except OSError:
            continue
    return False


@functools.lru_cache(maxsize=None)
def pyassimp_structs():
    """pyassimp's ``structs`` module, loaded without running the ``pyassimp``
    package's ``__init__`` (which searches for and opens a library itself),
    with :func:`abi.fix_bone_struct` applied."""
    spec = importlib.util.find_spec("pyassimp")
    folders = list(spec.submodule_search_locations or []) if spec else []
    if not folders:
        raise ModelError("pyassimp", "is not installed (./run.sh installs it: pip install "
                         "pyassimp==5.2.5)")
    file_spec = importlib.util.spec_from_file_location(
        "skelview_pyassimp_structs", os.path.join(folders[0], "structs.py"))
    module = importlib.util.module_from_spec(file_spec)
    file_spec.loader.exec_module(module)
    abi.fix_bone_struct(module)
    return module


_LIBRARIES: dict[str, Library] = {}


def library() -> Library:
    """The process-wide :class:`Library` for the current ``VIEWER_ASSIMP``
    choice (opened and checked on first use; raises ModelError naming the
    library when it cannot be found, opened or its layout is wrong)."""
    located = locate()
    lib = _LIBRARIES.get(located.path)
    if lib is None:
        lib = _LIBRARIES[located.path] = Library(located)
    return lib
