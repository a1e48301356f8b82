"""The DECISION controller layer: models, dataset, TBPTT training, runtime policy, ONNX export.

Public API: `build_model`, `MODELS`, `Policy`, `Command` (imports core.modes only). Importing the package
is light: torch comes with the first use of one of these names, so `decision-nav --help` does not load it.
"""

from core.lazy import lazy_exports

_LAZY = {
    "MODELS": "controller.registry",
    "build_model": "controller.registry",
    "Command": "controller.policy",
    "Policy": "controller.policy",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
