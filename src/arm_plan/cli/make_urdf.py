"""``arm-plan make-urdf``: a planar serial arm's URDF from its link lengths (metres; ``--l1 --l2``
for two links or ``--lengths`` for any number), capsule radii and masses.
"""

from __future__ import annotations

import argparse

from arm_plan.cli.common import UsageError, check_command_outputs, output

__all__ = ["cmd_make_urdf"]


def _make_urdf_lengths(args: argparse.Namespace) -> tuple[float, ...] | None:
    """The link lengths of ``make-urdf`` (metres) from ``--lengths``, or None for ``--l1``/``--l2``.

    Raises:
        UsageError: ``--lengths`` with ``--l1`` or ``--l2``, one of ``--l1``/``--l2`` alone, neither
            form, or a ``--lengths`` item that is not a number.
    """
    pair = [option for option, value in (("--l1", args.l1), ("--l2", args.l2)) if value is not None]
    if args.lengths is not None:
        if pair:
            raise UsageError(f"--lengths excludes {' and '.join(pair)}: give the lengths one way")
        lengths = []
        for item in args.lengths.split(","):
            try:
                lengths.append(float(item))
            except ValueError:
                message = f"--lengths must be link lengths in metres separated by commas, got {item.strip()!r} in {args.lengths!r}"
                raise UsageError(message) from None
        return tuple(lengths)
    if len(pair) == 1:
        other = "--l2" if pair[0] == "--l1" else "--l1"
        raise UsageError(f"{pair[0]} needs {other} (or give every length with --lengths)")
    if not pair:
        raise UsageError("make-urdf needs the link lengths: --lengths L1,L2,... (2 to 8 links) or --l1 and --l2")
    return None


def cmd_make_urdf(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    from arm_plan.errors import RobotError
    from arm_plan.output_files import write_outputs
    from arm_plan.robot.urdf_writer import make_serial_urdf, make_two_link_urdf, written_arm

    lengths = _make_urdf_lengths(args)
    out = output("--out", args.out)
    assert out is not None  # --out is required
    check_command_outputs(out)
    options = {
        "mass": args.mass,
        "density": args.density,
        "inertia": args.inertia,
        "velocity_limit": args.velocity_limit,
        "effort_limit": args.effort_limit,
    }
    # Built and verified in a private folder, then written by the output rules: the summary reads
    # that copy, never the target (a device or a FIFO cannot be read back).
    with tempfile.TemporaryDirectory(prefix="arm-plan-urdf.") as folder:
        staged = Path(folder) / (Path(args.out).name or "arm.urdf")
        try:
            if lengths is None:
                make_two_link_urdf(staged, args.l1, args.l2, args.radius, **options)
            else:
                make_serial_urdf(staged, lengths, args.radius, **options)
            arm = written_arm(staged)
        except RobotError as exc:  # name the file the user asked for, never the private copy
            raise RobotError(str(exc).replace(str(staged), args.out)) from None
        write_outputs([(out, staged.read_bytes())])
    masses = ", ".join(f"{m:g}" for m in arm.masses)
    if lengths is None:
        shape = f"L1 = {arm.lengths[0]:g} m, L2 = {arm.lengths[1]:g} m"
    else:
        shape = f"{len(arm.lengths)} links of {', '.join(f'{v:g}' for v in arm.lengths)} m"
    print(f"wrote {args.out}: {shape}, capsule radii {arm.radii} m, masses {masses} kg ({args.inertia} inertia)")
    return 0
