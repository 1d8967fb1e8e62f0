"""Polygon obstacles in the figures, the GIF and the meshcat page."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from arm_plan.geometry.obstacles import Polygon
from arm_plan.viz.meshcat_view import prism_mesh
from polygon_oracle import random_convex


def test_prism_mesh_is_closed_and_faces_outward():
    """Divergence theorem: the mesh's volume is area x height, and every face's normal points away
    from the prism's centre (the oracle: the shoelace area and the corners' mean)."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        polygon = Polygon(tuple(map(tuple, random_convex(rng, rng.uniform(-5, 5, 2), float(rng.uniform(0.5, 4))))))
        vertices, faces = prism_mesh(np.asarray(polygon.ccw), 2.0)
        v = np.asarray(polygon.ccw)
        area = 0.5 * abs(float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])))
        a, b, c = (vertices[faces[:, k]] for k in range(3))
        volume = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6
        assert volume == pytest.approx(area * 2.0, rel=1e-12)
        centre = vertices.mean(axis=0)
        normals = np.cross(b - a, c - a)
        assert np.all(np.einsum("ij,ij->i", normals, (a + b + c) / 3 - centre) > 0)
        edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        assert np.all(counts == 2)  # closed: every edge shared by exactly two triangles


def test_plot_animate_and_show_draw_polygon_scenes(cli, tmp_path):
    result = cli("plot", "wall-door-point", "--out-dir", str(tmp_path))
    assert result.code == 0, result.err
    pixels = np.asarray(Image.open(tmp_path / "path.png").convert("RGB"), dtype=int)
    r, g, b = (pixels[..., k] for k in range(3))
    assert np.count_nonzero((r > 200) & (g < 200) & (b < 200) & (r - g > 40)) > 2000  # the walls, box and disc
    gif = tmp_path / "arm.gif"
    assert cli("animate", "table-edge-arm", "--out", str(gif), "--fps", "2").code == 0
    assert Image.open(gif).n_frames == 8 * 2 + 1
    html = tmp_path / "scene.html"
    assert cli("show", "boxes-and-circles-arm", "--html", str(html)).code == 0
    assert html.stat().st_size > 10_000 and "<html" in html.read_text().lower()
