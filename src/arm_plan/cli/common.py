"""What every ``arm-plan`` command shares: the usage error (exit 2), the sample-count check
(:func:`check_samples`: sampling periods in seconds), reading SCENARIO and ``--robot``, checking
the outputs before any work (``-`` is stdout) and where the human-readable lines go.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING, TextIO

from arm_plan.errors import ArmPlanError

if TYPE_CHECKING:
    from arm_plan.output_files import Output
    from arm_plan.robot.arm import Arm
    from arm_plan.scenario import Scenario

__all__ = [
    "UsageError",
    "arm_for",
    "check_command_outputs",
    "check_samples",
    "dt_given",
    "exclusive_with_plan",
    "info_stream",
    "load",
    "max_samples",
    "output",
    "say",
    "wrote",
]


class UsageError(ArmPlanError, ValueError):
    """Options that do not go together, or a value out of bounds (exit code 2)."""


def max_samples() -> int:
    """Most samples any command may make (:data:`arm_plan.trajectory.polynomial.MAX_SAMPLES`, 2,000,000)."""
    from arm_plan.trajectory.polynomial import MAX_SAMPLES

    return MAX_SAMPLES


def check_samples(duration: float, dt: float, option: str | None, given: bool = True) -> None:
    """Refuse a sampling period that would make more than :func:`max_samples` samples (counted
    like :meth:`arm_plan.trajectory.polynomial.Trajectory.sample_times`), before any work.

    Args:
        duration: the trajectory's total time, seconds.
        dt: the sampling period, seconds.
        option: the option that sets ``dt`` (``"--dt"``), or None when ``dt`` is a fixed default
            the user cannot change here: the message then blames the durations.
        given: False when ``option`` was not given (its default): the message blames the
            durations first and says which ``option`` would do.

    Raises:
        UsageError: naming the option (or the durations), the count and the limit.
    """
    ratio = duration / dt
    limit = max_samples()
    if not math.isfinite(ratio) or math.ceil(ratio - 1e-9) + 1 > limit:
        if not math.isfinite(ratio):
            count = "infinitely many"
        else:  # a 301-digit count is written 8e+300, not in full
            samples = math.ceil(ratio - 1e-9) + 1
            count = f"{samples:,}" if samples < 10**21 else f"{float(samples):.3g}"
        if option is not None and not given:
            raise UsageError(
                f"the scenario's durations (total {duration:g} s) at the default {option} {dt:g} s make {count} samples, "
                f"more than the limit {limit:,}: shorten the durations, or give {option} >= {duration / (limit - 1) * (1 + 1e-6):.6g}"
            )
        if option is None:
            raise UsageError(
                f"the scenario's durations (total {duration:g} s) make {count} samples of its {dt:g} s clearance "
                f"profile, more than the limit {limit:,}: give durations of at most {dt * (limit - 1):g} s in total"
            )
        raise UsageError(
            f"{option} {dt:g} s over {duration:g} s makes {count} samples, more than the limit {limit:,}; "
            f"use {option} >= {duration / (limit - 1) * (1 + 1e-6):.6g}"
        )


def dt_given(args: argparse.Namespace) -> bool:
    """True when the user gave ``--dt`` (else a sample-count message blames the durations)."""
    return any(a == "--dt" or a.startswith("--dt=") for a in getattr(args, "given_options", ()))


def load(args: argparse.Namespace) -> Scenario:
    from arm_plan.io.scenario_file import load_scenario

    return load_scenario(args.scenario)


def arm_for(scenario: Scenario, robot: str | None) -> Arm | None:
    from arm_plan.robot.arm import Arm

    reference = scenario.robot if robot is None else robot
    if reference is None or reference == "none":
        return None
    return Arm(reference)


def check_command_outputs(*outputs: Output | None, args: argparse.Namespace | None = None) -> None:
    """Check the outputs before any work; none may overwrite SCENARIO or --plan."""
    from arm_plan.output_files import check_outputs

    inputs = {} if args is None else {"SCENARIO": getattr(args, "scenario", None), "--plan": getattr(args, "plan", None)}
    check_outputs(outputs, inputs)


def output(option: str, path: str | None, stdout: bool = False, kind: str = "file") -> Output | None:
    from arm_plan.output_files import Output

    if path is None:
        return None
    return Output(option, path, "folder" if kind == "folder" else "file", stdout)


def info_stream(*outputs: Output | None) -> TextIO:
    """Where human-readable lines go: stderr when an output is stdout, else stdout."""
    return sys.stderr if any(o is not None and o.reaches_stdout for o in outputs) else sys.stdout


def say(stream: TextIO, text: str) -> None:
    stream.write(text + "\n")


def wrote(stream: TextIO, output: Output | None, note: str = "") -> None:
    if output is not None and not output.reaches_stdout:
        say(stream, f"wrote {output.path}{note}")


def exclusive_with_plan(args: argparse.Namespace) -> None:
    if args.plan is None:
        return
    given = [
        name
        for name, value in (("SCENARIO", args.scenario), ("--mode", getattr(args, "mode", None)), ("--robot", args.robot))
        if value is not None
    ]
    if given:
        raise UsageError(f"--plan cannot be combined with {', '.join(given)}: the plan file fixes the scenario, mode and robot")
