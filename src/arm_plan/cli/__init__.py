"""The ``arm-plan`` command line: argument parsing, running each command, exit codes (design.md 4.4).

- :mod:`.parser`: every subcommand, its options and their help texts (declarations only);
- :mod:`.commands`: each command's run function and the error handling;
- :mod:`.sweep`: the ``sweep`` subcommand's options and what it runs.

Only this package knows argv and exit codes.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``arm-plan`` (:func:`arm_plan.cli.commands.main`); returns the exit code.

    The command's modules are imported here, inside the handler of Ctrl-C: one that arrives while
    they load is ``error: interrupted`` and exit 130, not a traceback.
    """
    try:
        from arm_plan.cli.commands import main as run

        return run(argv)
    except KeyboardInterrupt:  # between the import and run's own handler
        sys.stderr.write("error: interrupted\n")
        return 130
