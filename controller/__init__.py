"""The DECISION controller layer: models, dataset, TBPTT training, runtime policy, ONNX export.

Public API: `build_model`, `MODELS`, `Policy`, `Command` (imports stack.modes only).
"""

from controller.registry import MODELS, build_model

__all__ = ["MODELS", "Command", "Policy", "build_model"]


def __getattr__(name: str):
    if name in ("Policy", "Command"):
        from controller import policy

        return getattr(policy, name)
    raise AttributeError(f"module 'controller' has no attribute {name!r}")
