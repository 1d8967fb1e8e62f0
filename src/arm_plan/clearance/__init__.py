"""Clearances: exact signed distances of every body to every obstacle, and bounds between samples.

- :mod:`.engine`: :class:`ClearanceEngine` (coal distances per timestep);
- :mod:`.profile`: its results, clearance profiles (:class:`~.profile.ClearanceProfile`, :func:`~.profile.assert_clear`);
- :mod:`.shapes`, :mod:`.pinocchio_pairs`: obstacles as coal shapes; the (body, obstacle) pairs as
  a Pinocchio geometry model;
- :mod:`.broad_phase`: bounding balls, so pairs that cannot be near are not computed;
- :mod:`.certify`, :mod:`.bounds`, :mod:`.tip_bounds`, :mod:`.polygon_bounds`: a lower bound on
  the clearance over the whole continuous trajectory (docs/certification.md); :mod:`.certify`
  splits the intervals, :mod:`.interval_bounds` bounds each one, :mod:`.certification` is the
  result and the assumptions checked;
- :mod:`.chain_certify`: the same over an arm of N >= 3 joints' continuous motion
  (:func:`~.chain_certify.certify_motion`), its bounds per interval in :mod:`.chain_bounds`.

Metres and seconds. Nothing here knows about scenario files or planning.
"""
