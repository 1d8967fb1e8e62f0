"""``python -m arm_plan.cli``: the ``arm-plan`` command."""

from arm_plan.cli import main

raise SystemExit(main())
