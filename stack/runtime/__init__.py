"""The running stack: what `decision-nav run` is, and what every app and experiment drives.

Message types and their wire encoding (`messages`), key expressions (`keys`), the zenoh transport
(`bus`), its security model (`credentials`, `busauth`, `access`), the five nodes (`nodes/`: a pure core
and a thin zenoh adapter each), the controller node's behaviours and their arbiter (`behaviors`,
`arbiter`), the configuration of a run (`runconfig`, `components`, `config`), the robot backends
(`robots`), the launcher and its node-group processes (`launch`, `groups`, `split`), recording
(`record`), the whole stack in lockstep with the simulator (`lockstep`) and counted warnings
(`warncount`).

The bottom of `stack`: it imports neither `stack.apps` nor `stack.experiments` (nor `stack.cli`);
tests/test_import_layers.py holds that order (docs/architecture.md, "Import direction").
"""
