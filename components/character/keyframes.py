"""A joint's keyframes: a handle onto the model's clips (stored once per model)."""
from __future__ import annotations

from game.core.model import KINDS, Model, Track


class Keyframes:
    """Keys of joint ``joint`` of ``model``, per clip and kind."""

    __slots__ = ("model", "joint")

    def __init__(self, model: Model, joint: int):
        self.model = model
        self.joint = joint

    def track(self, clip: int, kind: str) -> Track | None:
        """``kind`` is 'translation', 'rotation' or 'scale'; ``None`` = rest value."""
        return self.model.clips[clip].tracks(kind).track(self.joint)

    def counts(self, clip: int) -> dict[str, int]:
        """Number of keys per kind in ``clip`` (0 = no track)."""
        out = {}
        for kind in KINDS:
            found = self.track(clip, kind)
            out[kind] = found.count if found is not None else 0
        return out
