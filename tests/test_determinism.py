"""The test suite is deterministic by default: hypothesis draws the same examples on every run."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import EXPLORE_FACTOR, PROFILE, max_examples

pytestmark = pytest.mark.skipif(PROFILE != "deterministic", reason="HYPOTHESIS_PROFILE=explore is random on purpose")


def test_the_default_profile_is_derandomized_without_database_or_deadline():
    current = settings.default
    assert current.derandomize is True
    assert current.database is None
    assert current.deadline is None
    assert max_examples(40) == 40 and EXPLORE_FACTOR > 1


def test_two_runs_draw_the_same_examples():
    def record() -> list[tuple[float, int]]:
        seen: list[tuple[float, int]] = []

        @settings(max_examples=30)
        @given(st.floats(-1e6, 1e6), st.integers(0, 2**40))
        def probe(x: float, k: int) -> None:
            seen.append((x, k))

        probe()
        return seen

    first, second = record(), record()
    assert len(first) == 30 and len(set(first)) > 20  # real, varied examples
    assert first == second


def test_the_examples_do_not_depend_on_the_modules_imported(tmp_path, monkeypatch):
    def record() -> list[float]:
        seen: list[float] = []

        @settings(max_examples=300)
        @given(st.floats(0.0, 1.0))
        def probe(x: float) -> None:
            seen.append(x)

        probe()
        return seen

    before = record()
    # A "local" module full of literals in the drawn range, as a new package module would be.
    literals = ", ".join(f"{0.1 + k * 0.0123457:.9f}" for k in range(60))
    (tmp_path / "many_literals.py").write_text(f"VALUES = [{literals}]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import many_literals  # noqa: F401

    after = record()
    assert len(set(before)) > 200  # real, varied examples
    assert after == before
