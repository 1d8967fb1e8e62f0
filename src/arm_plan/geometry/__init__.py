"""Planar geometry: the obstacles and the tangent constructions (metres).

- :mod:`.obstacles`: circles (:class:`Obstacle`), convex polygons and rectangles (vertical prisms
  of which only the cross-section matters), their signed distances;
- :mod:`.tangents`: tangent points to circles, line intersections, segment distances.

Nothing here knows about robots, plans or scenario files.
"""
