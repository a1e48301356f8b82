"""What users start: the subcommands that drive or watch a running stack, the demo and the console.

`run`, `goto`, `status`, `estop`, `teleop`, `replay` and `bench stack|cli|maps` (`commands`; the work is
in `stack.runtime` and `stack.experiments`), the bus credentials commands (`bus_cli`), keyboard driving
and recorded demonstrations (`teleop`, `demos`), playback and rendering of a recorded run (`replay`), the
demo (`demo_cli` the command, `demo` one run, `demo_drive` its drivers, `demo_scene`, `demo_report`,
`demo_sweep`, `demo_errors`) and the operator console in the browser (`console/`, docs/console.md).

The top of `stack` below `stack.cli`: it may import `stack.runtime` and `stack.experiments`, and
nothing of `stack` imports it but `stack.cli` (tests/test_import_layers.py).
"""
