"""Obstacle shapes: circles, rectangles and convex polygons, their scenario keys and bad input.

Oracles: the rectangle's corners written out by hand, the winding-test signed distance of
tests/polygon_oracle.py, and the CLI's one-line errors (exit 2).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from arm_plan import Obstacle, Polygon, Rectangle, load_plan, load_scenario
from arm_plan.errors import ScenarioError
from arm_plan.sweeps.grid import Axis, Grid, SweepError, base_values, check_grid, variant
from polygon_oracle import point_polygon_sd

from conftest import assert_one_line_error

HEAD = """durations = [4.0]
[[waypoints]]
position = [-5.0, -5.0]
[[waypoints]]
position = [5.0, -5.0]
[[obstacles]]
center = [0.0, 8.0]
radius = 1.0
[[obstacles]]
"""


def test_rectangle_corners_and_either_winding():
    r = Rectangle((1.0, 2.0), (4.0, 2.0), 0.5)
    c, s = math.cos(0.5), math.sin(0.5)
    expected = [(1 + c * x - s * y, 2 + s * x + c * y) for x, y in ((-2, -1), (2, -1), (2, 1), (-2, 1))]
    np.testing.assert_allclose(np.array(r.vertices), np.array(expected), atol=1e-15)
    assert r.center == (1.0, 2.0) and r.kind == "rectangle"
    clockwise = Polygon(((0.0, 0.0), (0.0, 2.0), (3.0, 0.0)))
    counter = Polygon(((0.0, 0.0), (3.0, 0.0), (0.0, 2.0)))
    points = np.random.default_rng(0).uniform(-2, 4, (500, 2))
    for p in (clockwise, counter):
        np.testing.assert_allclose(p.signed_distance(points), point_polygon_sd(points, [(0, 0), (3, 0), (0, 2)]), atol=1e-12)
    assert clockwise.vertices == ((0.0, 0.0), (0.0, 2.0), (3.0, 0.0))  # kept as given
    # a corner on a straight edge is dropped from the shape, not refused
    assert Polygon(((0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 2.0))).ccw.shape == (3, 2)


def test_scenario_keys_load_every_kind(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        HEAD + "center = [3.0, 1.0]\nsize = [2.0, 0.5]\nangle = 0.25\n[[obstacles]]\nvertices = [[6.0, 0.0], [8.0, 0.5], [7.0, 2.0]]\n"
    )
    scenario = load_scenario(path)
    circle, rectangle, polygon = scenario.obstacles
    assert isinstance(circle, Obstacle) and circle.radius == 1.0
    assert isinstance(rectangle, Rectangle) and rectangle.size == (2.0, 0.5) and rectangle.angle == 0.25
    assert isinstance(polygon, Polygon) and not isinstance(polygon, Rectangle) and len(polygon.vertices) == 3
    path.write_text(HEAD + "center = [3.0, 1.0]\nsize = [2.0, 0.5]\n")
    assert load_scenario(path).obstacles[1].angle == 0.0  # type: ignore[union-attr]


BAD = [
    ("vertices = [[0, 0], [1, 1], [2, 2]]", "obstacles[1]", "all on one line"),
    ("vertices = [[0, 0], [1, 0], [1, 0], [0, 1]]", "obstacles[1]", "repeated"),
    ("vertices = [[0, 0], [2, 0], [1, 0.2], [1, 2]]", "obstacles[1]", "not convex", "several convex polygons, which may overlap"),
    ("vertices = [[0, 0], [2, 0], [0, 2], [2, 2]]", "obstacles[1]", "not convex", "several convex"),
    ("vertices = [[0, 0], [1, 0]]", "obstacles[1].vertices", "3 or more"),
    ("vertices = [[0, 0], [1, 0], [0, inf]]", "obstacles[1].vertices[2][1]", "finite"),
    ("vertices = [[0, 0], [1, 0], [0, nan]]", "obstacles[1].vertices[2][1]", "finite"),
    ("center = [1, 1]\nsize = [0, 1]", "obstacles[1].size", "> 0"),
    ("center = [1, 1]\nsize = [2, -1]", "obstacles[1].size", "> 0"),
    ("center = [1, 1]\nsize = [2, 1]\nangle = nan", "obstacles[1].angle", "finite"),
    ("center = [1, inf]\nsize = [2, 1]", "obstacles[1].center[1]", "finite"),
    ("center = [1, 1]\nradius = 1\nsize = [1, 1]", "obstacles[1]", "exactly one of radius", "radius and size"),
    ("center = [1, 1]", "obstacles[1]", "exactly one of radius", "gives none"),
    ("center = [1, 1]\nvertices = [[0, 0], [1, 0], [0, 1]]", "obstacles[1].center", "does not apply to a polygon"),
    ("center = [1, 1]\nradius = 1\nangle = 0.3", "obstacles[1].angle", "does not apply to a circle"),
    ("size = [1, 1]", "obstacles[1].center", "required"),
    ("center = [1, 1]\nsize = [1, 1]\nangel = 0.3", "did you mean 'angle'"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[-1] for c in BAD])
def test_bad_obstacles_are_one_line_exit_2(cli, tmp_path, case):
    text, *fragments = case
    path = tmp_path / "bad.toml"
    path.write_text(HEAD + text + "\n")
    with pytest.raises(ScenarioError):
        load_scenario(path)
    result = cli("plan", str(path), "--out", str(tmp_path / "plan.json"))
    assert_one_line_error(result, *fragments)
    assert not (tmp_path / "plan.json").exists()


def test_shift_seed_and_bisect_are_refused_for_polygons(cli, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(HEAD + "center = [0.0, -5.0]\nsize = [1.0, 3.0]\n")
    for shift in ("seed", "bisect"):
        assert_one_line_error(cli("plan", str(path), "--shift", shift), f"shift '{shift}'", "obstacle 1 is a rectangle", "optimal")
    assert cli("plan", str(path)).code == 0


def test_plan_json_and_csv_name_polygons_by_index(cli, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        HEAD + "center = [0.0, -5.0]\nsize = [1.0, 3.0]\nangle = 0.2\n[[obstacles]]\nvertices = [[3.0, -6.0], [4.0, -6.5], [3.5, -4.5]]\n"
    )
    out, csv = tmp_path / "plan.json", tmp_path / "c.csv"
    assert cli("plan", str(path), "--out", str(out), "--csv", str(csv)).code == 0
    data = json.loads(out.read_text())
    assert data["obstacles"][1] == {"center": [0.0, -5.0], "size": [1.0, 3.0], "angle": 0.2}
    assert data["obstacles"][2] == {"vertices": [[3.0, -6.0], [4.0, -6.5], [3.5, -4.5]]}
    assert data["scenario"]["obstacles"] == data["obstacles"]
    header = csv.read_text().splitlines()[0].split(",")
    assert [h for h in header if h.startswith("clearance_")] == ["clearance_tip_0", "clearance_tip_1", "clearance_tip_2"]
    loaded = load_plan(out)  # the saved scenario reads back, re-validated, the same shapes
    assert loaded.scenario.obstacles == load_scenario(path).obstacles


def test_sweep_keys_of_rectangles_and_polygons(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        HEAD + "center = [0.0, -1.0]\nsize = [1.0, 3.0]\nangle = 0.2\n[[obstacles]]\nvertices = [[3.0, 0.0], [4.0, -0.5], [3.5, 1.5]]\n"
    )
    scenario = load_scenario(path)
    grid = Grid(
        tuple(
            Axis(k, (v,))
            for k, v in [
                ("obstacles[1].angle", 0.7),
                ("obstacles[1].size[0]", 2.0),
                ("obstacles[1].size[1]", 0.5),
                ("obstacles[2].offset.x", 1.5),
                ("obstacles[2].offset.y", -2.0),
                ("obstacles[1].center.x", 0.5),
            ]
        )
    )
    check_grid(grid, scenario, False)
    assert base_values(grid, scenario, None) == (0.2, 1.0, 3.0, 0.0, 0.0, 0.0)
    moved = variant(scenario, grid.keys, (0.7, 2.0, 0.5, 1.5, -2.0, 0.5))
    rectangle, polygon = moved.obstacles[1], moved.obstacles[2]
    assert rectangle == Rectangle((0.5, -1.0), (2.0, 0.5), 0.7)
    assert polygon.vertices == ((4.5, -2.0), (5.5, -2.5), (5.0, -0.5))
    for key in ("obstacles[2].radius", "obstacles[2].center.x", "obstacles[1].radius", "obstacles[0].angle"):
        with pytest.raises(SweepError, match="has no"):
            check_grid(Grid((Axis(key, (1.0,)),)), scenario, False)
    with pytest.raises(ScenarioError, match=r"obstacles\[1\].size\[0\]"):
        variant(scenario, ("obstacles[1].size[0]",), (0.0,))
