"""Joint motion, torques, their peaks against the joint limits, and how plans report them (design.md 6.1).

- :mod:`.model`: q, q̇, q̈ from the tip's derivatives and inverse dynamics, closed forms and
  Pinocchio references (two joints; ``torques_rnea`` for any number).
- :mod:`.chain`: arms of 3 or more joints: their motion's smooth pieces, q, q̇, q̈ and RNEA torques.
- :mod:`.peaks`: peaks over the whole continuous trajectory (``joint_profile``) and its velocity jumps;
- :mod:`.joint_limits`: the limits in force (URDF and scenario) and the joint profile's types;
- :mod:`.peak_search`: the piecewise sample-bracket-refine search for local maxima;
- :mod:`.two_joint_peaks`: the two-joint closed forms as the search's kernel.
- :mod:`.tip_peaks`: the tip's exact speed and acceleration peaks against the tip limits.

A plan's joint profile, its JSON ``joints``, CSV columns and summary lines are a higher layer's:
:mod:`arm_plan.io.joint_outputs`.
"""

from __future__ import annotations

from arm_plan.dynamics.model import JointMotion, PlanarModel, joint_motion, joint_motion_pinocchio, torques, torques_rnea
from arm_plan.dynamics.peaks import QUANTITIES, JointLimits, JointProfile, joint_profile, resolve_limits
from arm_plan.dynamics.tip_peaks import TipLimits, TipProfile, tip_profile

__all__ = [
    "QUANTITIES",
    "JointLimits",
    "JointMotion",
    "JointProfile",
    "PlanarModel",
    "TipLimits",
    "TipProfile",
    "joint_motion",
    "joint_motion_pinocchio",
    "joint_profile",
    "resolve_limits",
    "tip_profile",
    "torques",
    "torques_rnea",
]
