"""The arm: a URDF read, checked and loaded into Pinocchio, its bodies and their planar shadows.

- :mod:`.urdf_files`: finding bundled URDFs, checking the XML before Pinocchio reads it, loading;
- :mod:`.arm`: :class:`Arm` (forward kinematics, Jacobian, analytic IK with an elbow sign);
- :mod:`.bodies`, :mod:`.shadows`: every collision geometry as a body with its exact planar shadow;
- :mod:`.link_shadows`: those shadows fixed in their link frames (for the certificate);
- :mod:`.urdf_writer`: planar serial arms of 2 to 8 links written with yourdfpy (``arm-plan
  make-urdf``), their values checked by :mod:`.urdf_values`;
- :mod:`.made_arm`: an arm's make-urdf parameters, to write it again with other lengths (sweeps).

Lengths in metres, angles in radians. Nothing here knows about obstacles, scenarios or plans.
"""
