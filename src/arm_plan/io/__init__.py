"""Files in and out: scenario files, plan files, the CSV and the text summaries.

- :mod:`.scenario_file`: TOML in, a validated :class:`arm_plan.scenario.Scenario` out;
- :mod:`.plan_outputs`: the plan JSON (lossless, versioned);
- :mod:`.clearance_csv`: the clearance CSV;
- :mod:`.summaries`: the text summaries of plans and clearance profiles;
- :mod:`.joint_outputs`: the joints' JSON, CSV columns and ``limits`` line;
- :mod:`.plan_file`: :func:`load_plan`, the plan rebuilt from the file without planning again;
- :mod:`.plan_validation`: the file checked against the schema and against itself first.

Writing itself goes through :mod:`arm_plan.output_files` (checked first, all or nothing).
"""
