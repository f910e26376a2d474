"""The materials of an imported scene: name, diffuse colour, diffuse texture.

A material never makes a model fail to load: one whose properties cannot be
read gets the default look.  Colours are clipped to 0..1; a texture is
kept only when its file is found (as given, or beside the model file).
"""
from __future__ import annotations

import ctypes
import os

import numpy as np

from game.core.model import Material
from game.io.assimp import abi

_FLOAT, _STRING = 1, 3            # aiPropertyTypeInfo
_DIFFUSE_TEXTURE = 1              # aiTextureType_DIFFUSE


def safe_material(scene, index: int, path: str) -> Material:
    """A material, or the default look when its properties cannot be read
    (a material never makes a model fail to load)."""
    try:
        return _read_material(scene.mMaterials[index].contents, path)
    except (ValueError, OSError, UnicodeError):
        return Material()


def _read_material(material, path: str) -> Material:
    """Name, diffuse colour and diffuse texture file of an aiMaterial."""
    out = Material()
    for k in range(material.mNumProperties):
        prop = material.mProperties[k].contents
        key = abi.ai_string(prop.mKey)
        if not prop.mData or prop.mDataLength == 0:
            continue
        data = ctypes.string_at(prop.mData, prop.mDataLength)
        if key == "?mat.name" and prop.mType == _STRING:
            out.name = _property_string(data)
        elif key == "$clr.diffuse" and prop.mType == _FLOAT and prop.mDataLength >= 12:
            rgb = np.frombuffer(data[:12], dtype=np.float32)
            if np.all(np.isfinite(rgb)):
                out.diffuse = tuple(float(x) for x in np.clip(rgb, 0.0, 1.0))
        elif key == "$tex.file" and prop.mSemantic == _DIFFUSE_TEXTURE and prop.mIndex == 0 \
                and prop.mType == _STRING:
            out.texture = _texture_path(_property_string(data), path)
    return out


def _property_string(data: bytes) -> str:
    """An aiString stored in a material property (uint32 length, then bytes)."""
    length = int.from_bytes(data[:4], "little")
    return data[4:4 + length].decode("utf-8", "replace")


def _texture_path(name: str, model_path: str) -> str | None:
    """The texture file on disk: as given, next to the model, or by file name
    next to the model; None for embedded textures ('*0') or missing files."""
    if not name or name.startswith("*"):
        return None
    folder = os.path.dirname(os.path.abspath(model_path))
    name = name.replace("\\", "/")
    for candidate in (name, os.path.join(folder, name), os.path.join(folder, os.path.basename(name))):
        if os.path.isfile(candidate):
            return os.path.abspath(candidate)
    return None
