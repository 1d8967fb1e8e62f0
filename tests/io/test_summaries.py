"""The text summaries: small lengths in scientific notation, a tiny certified bound never printed as 0."""

from __future__ import annotations

import dataclasses
import math

import pytest

from arm_plan import Arm, load_scenario, plan
from arm_plan.io.summaries import metres, plan_summary


@pytest.fixture(scope="module")
def task3():
    return plan(load_scenario("report-task3"), Arm("two_link"))


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (0.157595433, "0.157595433"),
        (1.3e-13, "1.3e-13"),
        (-2.5e-9, "-2.5e-09"),
        (0.0, "0.000000000"),
        (12.5, "12.500000000"),
    ],
)
def test_small_lengths_print_in_scientific_notation(value, text):
    assert metres(value) == text
    assert math.isclose(float(metres(value)), value, rel_tol=0.05, abs_tol=1e-12)  # never rounds a bound to 0


def test_a_tiny_certified_bound_is_not_printed_as_zero(task3):
    tiny = dataclasses.replace(task3, certified_min_clearance=1.3e-13)
    summary = plan_summary(tiny)
    assert "clearance >= 1.3e-13 m" in summary and "0.000000000 m over" not in summary
