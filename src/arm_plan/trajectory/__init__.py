"""Trajectories in time: piecewise polynomials through knots, and time laws along them.

- :mod:`.polynomial`: :func:`traj_gen` (the report's ``TrajGen01``) and :class:`Trajectory`, a
  piecewise polynomial of odd order P in local time (metres, seconds);
- :mod:`.taylor`: the exact solve behind it (integer Taylor-form inverse, one rounding);
- :mod:`.time_law`: a monotone time law s(t) (path seconds against executed seconds) and the
  timed path p(s(t)) it executes.

Nothing here knows about robots, obstacles or files.
"""
