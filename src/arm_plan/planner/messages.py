"""How the planner names things in its messages: waypoints ``A``, ``B``, ... and points ``(x, y)``."""

from __future__ import annotations

from collections.abc import Sequence

from arm_plan.types import FloatArray

__all__ = ["fmt", "waypoint_names"]


def waypoint_names(count: int) -> list[str]:
    """ "A", "B", ... for waypoints (``#i`` beyond Z)."""
    return [chr(ord("A") + i) if i < 26 else f"#{i}" for i in range(count)]


def fmt(p: Sequence[float] | FloatArray) -> str:
    """``(x, y)`` with 6 significant digits."""
    return f"({p[0]:.6g}, {p[1]:.6g})"
