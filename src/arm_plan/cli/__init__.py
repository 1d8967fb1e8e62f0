"""The ``arm-plan`` command line: argument parsing, running each command, exit codes (design.md 4.4).

- :mod:`.parser`: every subcommand, its options and their help texts (declarations only);
- :mod:`.commands`: the parser wired to each command's run function, and the error handling;
- :mod:`.common`: what the commands share (usage errors, the sample-count check, outputs);
- :mod:`.plan_commands`: ``traj``, ``plan`` and ``clearance``;
- :mod:`.view_commands`: ``plot``, ``animate`` and ``show``;
- :mod:`.make_urdf`: ``make-urdf``;
- :mod:`.sweep`: the ``sweep`` subcommand's options and what it runs;
- :mod:`.interrupts`: Ctrl-C and SIGTERM as an interrupt that is never lost.

Only this package knows argv and exit codes.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``arm-plan`` (:func:`arm_plan.cli.commands.main`); returns the exit code.

    The command's modules are imported here, inside the handler of Ctrl-C and SIGTERM
    (:func:`arm_plan.cli.interrupts.interrupts_raise`): one that arrives while they load is
    ``error: interrupted`` and exit 130, not a traceback, and never lost.
    """
    _reopen_closed_standard_streams()
    code: int | None = None
    try:
        from arm_plan.cli.interrupts import interrupts_raise

        with interrupts_raise():
            from arm_plan.cli.commands import main as run

            code = run(argv)
            return code
    except KeyboardInterrupt:  # between the import and run's own handler, or raised again at the end
        if code != 130:  # run said it already (it handled another interrupt): one line
            sys.stderr.write("error: interrupted\n")
        return 130


def _reopen_closed_standard_streams() -> None:
    """A closed standard descriptor (``arm-plan plan >&-``) is opened on ``/dev/null``: else
    Python's ``sys.stdout`` is None (the summary was an AttributeError traceback, exit 1) and the
    next file opened, an output's temporary file, would get descriptor 1 (C code writing to
    stdout would write into it). The summary of a closed stdout goes nowhere, as ``>/dev/null``."""
    for fd, name in ((0, "stdin"), (1, "stdout"), (2, "stderr")):
        try:
            os.fstat(fd)
        except OSError:
            opened = os.open(os.devnull, os.O_RDWR)  # the lowest free descriptor: fd itself
            if opened != fd:
                os.dup2(opened, fd)
                os.close(opened)
            if getattr(sys, name) is None:
                setattr(sys, name, open(fd, "r" if fd == 0 else "w", encoding="utf-8", closefd=False))
