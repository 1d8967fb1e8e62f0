"""The arm: a URDF read, checked and loaded into Pinocchio, its bodies and their planar shadows.

- :mod:`.urdf_files`: finding bundled URDFs, checking the XML before Pinocchio reads it, loading;
- :mod:`.arm`: :class:`Arm` (forward kinematics, Jacobian, analytic IK with an elbow sign);
- :mod:`.bodies`, :mod:`.shadows`: every collision geometry as a body with its exact planar shadow;
- :mod:`.link_shadows`: those shadows fixed in their link frames (for the certificate);
- :mod:`.urdf_writer`: planar arms written with yourdfpy (``arm-plan make-urdf``).

Lengths in metres, angles in radians. Nothing here knows about obstacles, scenarios or plans.
"""
