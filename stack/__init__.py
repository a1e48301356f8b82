"""The top layer, which assembles every other: one job per sub-package, and the one console script.

`stack.runtime` (the running stack: messages, keys, the bus and its security, the nodes, the launcher),
`stack.experiments` (evaluation, reproduction, the ladder, figures, the benchmarks), `stack.apps` (what
users start: run/goto/status/teleop/replay, the demo, the operator console) and `stack.cli`
(`decision-nav`, which collects every layer's subcommands). Each imports only those before it in that
order (tests/test_import_layers.py; docs/architecture.md, "Import direction").
"""
