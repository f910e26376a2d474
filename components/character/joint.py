"""Who a joint is and where it hangs."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Parent:
    """The parent joint's entity (``None`` for a root).  Hidden FBX helper
    joints are real parents here; only display skips them."""

    entity: int | None


@dataclass
class Joint:
    """Joint ``index`` of a character's skeleton."""

    name: str
    index: int
    character: int          # the character entity
    hidden: bool = False    # an assimp FBX helper node
    end_site: bool = False  # a leaf
