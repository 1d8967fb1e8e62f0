"""A check's answer: :class:`Verdict` (clear or not, and the clearance that decided it)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from arm_plan.clearance.engine import Worst
from arm_plan.trajectory.polynomial import Trajectory

if TYPE_CHECKING:
    from arm_plan.clearance.certify import Certification

__all__ = ["Verdict"]


@dataclass(frozen=True)
class Verdict:
    """Whether a trajectory is clear, and the clearance that decided it.

    Attributes:
        clear: True when the deciding clearance exceeds the margin.
        worst: the smallest clearance found and where (None without obstacles). For a certified
            check that passed, ``worst.clearance`` is the certified lower bound; otherwise the
            smallest clearance sampled.
        certification: the certificate that decided it, when one was computed (None for a
            screen or a sampled check).
        sampled: the smallest clearance evaluated (a sample or a refined minimum, an upper
            bound on the true minimum), when known.
        trajectory: the trajectory judged, when the verdict carries a certificate (so it is
            never taken for another's).
    """

    clear: bool
    worst: Worst | None
    certification: Certification | None = None
    sampled: Worst | None = None
    trajectory: Trajectory | None = field(default=None, repr=False, compare=False)

    def reason(self) -> str:
        """One line: which body is how far from which obstacle, when."""
        w = self.worst
        if w is None:
            return "no obstacle"
        return f"{w.body} is {w.clearance:.6g} m from obstacle {w.obstacle} at t = {w.time:.6g} s"
