"""The plan JSON: extra keys taken, every float at full precision (the CSV: test_clearance_csv; the
summaries: test_summaries)."""

from __future__ import annotations

import pytest

from arm_plan import Arm, load_scenario, plan
from arm_plan.io.plan_outputs import plan_to_dict


@pytest.fixture(scope="module")
def task3():
    return plan(load_scenario("report-task3"), Arm("two_link"))


def test_plan_dict_takes_extra_keys_and_full_precision(task3):
    data = plan_to_dict(task3, extra={"joints": None})
    assert "joints" in data and data["schema_version"] == 3
    x, _ = task3.trajectory.coefficient_matrices()
    assert data["coefficients"]["x"] == x.T.tolist()  # exactly the in-memory floats
    assert data["certified_min_clearance"] == task3.certified_min_clearance
