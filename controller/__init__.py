"""The DECISION controller layer: models, dataset, TBPTT training, runtime policy, ONNX export.

Public API: `build_model`, `MODELS`, `Policy`, `Command` (imports core.modes only). Importing the package
is light: torch comes with the first use of one of these names, so `decision-nav --help` does not load it.
"""

__all__ = ["MODELS", "Command", "Policy", "build_model"]


def __getattr__(name: str):
    if name in ("MODELS", "build_model"):
        from controller import registry

        return getattr(registry, name)
    if name in ("Policy", "Command"):
        from controller import policy

        return getattr(policy, name)
    raise AttributeError(f"module 'controller' has no attribute {name!r}")
