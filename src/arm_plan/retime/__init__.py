"""Retiming a plan to its joint limits, its path unchanged.

- :mod:`.scaling`: ``--retime uniform`` (one time scale), ``optimal`` (the time law of
  :mod:`.optimal`) and the deprecated per-segment ``segments``;
- :mod:`.optimal`: the fastest monotone time law along the path (TOPP-RA's reachability analysis)
  within every joint's velocity, acceleration and effort limit.
"""
