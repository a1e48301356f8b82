"""The ground floor: what every layer shares. It imports nothing of ours but itself, and runs on the stdlib.

`core.modes` (the four intentions, `Mode`), `core.errors` (`UserError`, `confined_path`), `core.argtypes`
(argparse types for numbers at a CLI, and `NavArgumentParser`), `core.outputs` (CLI output paths,
`write_json`) and `core.protocols` (the collaborators the node cores call, as `typing.Protocol`s). The
layer order above it is held by `tests/test_import_layers.py`.
"""
