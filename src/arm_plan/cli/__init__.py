"""The ``arm-plan`` command line: argument parsing, running each command, exit codes (design.md 4.4).

- :mod:`.parser`: every subcommand, its options and their help texts (declarations only);
- :mod:`.commands`: each command's run function and the error handling;
- :mod:`.sweep`: the ``sweep`` subcommand's options and what it runs.

Only this package knows argv and exit codes.
"""

from __future__ import annotations

from arm_plan.cli.commands import main

__all__ = ["main"]
