"""The paper's experiments and the benchmarks: what measures the stack rather than runs it.

Seeded evaluation trials (`evaluate`), the paper's tables and figures (`report`, `figures`), the
reproduction recipe (`reproduce`), the per-task learning ladder (`ladder`), the closed-loop evaluator of
`decision-nav train --eval-every` (`train_eval`), the benchmarks `decision-nav bench stack|cli|maps`
(`bench`, `bench_cli`, `bench_maps`) and the `eval`, `reproduce`, `dagger`, `ladder` and `figures`
subcommands (`cli`).

Above `stack.runtime` (the benchmarks drive the running stack), below `stack.apps` (which registers the
benchmarks' subcommands): it never imports `stack.apps` (tests/test_import_layers.py).
"""
