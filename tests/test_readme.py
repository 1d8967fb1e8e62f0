"""The README's sample outputs are what the tool prints: each block is compared with a real run."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import run_process

README = Path(__file__).resolve().parents[1] / "README.md"


def _block(first_line: str) -> str:
    """The fenced block of README.md whose first line starts with ``first_line``."""
    blocks, current = [], None
    for line in README.read_text(encoding="utf-8").splitlines(keepends=True):
        if line.startswith("```"):
            if current is None:
                current = []
            else:
                blocks.append("".join(current))
                current = None
        elif current is not None:
            current.append(line)
    found = [b for b in blocks if b.startswith(first_line)]
    assert len(found) == 1, f"{len(found)} README blocks start with {first_line!r}"
    return found[0]


@pytest.mark.parametrize(
    ("argv", "first_line"),
    [
        (("plan",), "plan: Report Task 3"),  # the quick start
        (("plan", "--retime", "uniform"), "$ arm-plan plan --retime uniform"),  # the block shows its command first
    ],
)
def test_the_readme_outputs_are_pasted_from_a_run(argv, first_line, tmp_path):
    result = run_process(*argv, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    block = _block(first_line)
    expected = block.split("\n", 1)[1] if first_line.startswith("$ ") else block
    assert result.stdout == expected


def test_the_readme_tip_limits_block_is_pasted_from_a_run(tmp_path):
    """The tip limits section: its scenario block written to tip.toml, its command run beside it."""
    (tmp_path / "tip.toml").write_text(_block("# tip.toml"), encoding="utf-8")
    block = _block("$ arm-plan plan tip.toml --retime optimal")
    result = run_process("plan", "tip.toml", "--retime", "optimal", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout == block.split("\n", 1)[1]


def test_the_n_joint_section_quotes_a_run():
    """The 'Arms of N joints' numbers are those of scripts/chain_pictures.py's plan, which the
    README names with its picture."""
    from arm_plan import Arm, load_scenario, plan

    result = plan(load_scenario("report-task3"), Arm("three_link"))
    assert result.worst is not None and result.profile.q is not None
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Arms of N joints") : text.index("## Joint limits, dynamics and retiming")]
    quoted = (
        f"elbow {result.elbow:+d}, path {result.path_length:.6f} m and a minimum clearance of {result.min_clearance:.9f} m "
        f"(link {result.worst.body.removeprefix('link')} at t = {result.worst.time:.3f} s"
    )
    assert quoted in " ".join(section.split()), quoted
    assert f"{result.profile.q.shape}" in section and "scripts/chain_pictures.py" in section
    assert (README.parent / "docs" / "img" / "three_link_task3.png").stat().st_size > 10_000
    assert (README.parent / "scripts" / "chain_pictures.py").exists()
