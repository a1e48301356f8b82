"""Reading a torch weights file safely (`weights_only`), every failure one `CheckpointError`.

Its own module so that `controller.checkpoint` (which imports the model registry) and
`controller.resnet` (a model of that registry, loading torchvision weights) both import it
without a cycle.
"""

from __future__ import annotations

import pickle
import warnings
from pathlib import Path
from typing import Any

import torch

from controller.errors import CheckpointError


def load_weights(path: Path, map_location: str = "cpu", *, tensors: bool = True) -> dict[Any, Any]:
    """`torch.load(path, weights_only=True)`, any failure (a corrupt, truncated or foreign file, a
    pickle payload that is not plain tensors) a one-line `CheckpointError` naming the file; the
    result must be a dict (of name -> tensor when `tensors`)."""
    if not path.is_file():
        raise CheckpointError(f"{path}: missing")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # torch warns about pickle protocols of foreign files
            state = torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError:
        raise CheckpointError(
            f"{path}: not a weights file (it holds objects other than tensors, or is not a torch file); "
            "use a checkpoint written by `decision-nav train`"
        ) from None
    except (EOFError, RuntimeError, ValueError, OSError, TypeError, AttributeError, KeyError, IndexError) as err:
        why = " ".join(str(err).split())[:160] or type(err).__name__
        raise CheckpointError(f"{path}: corrupt or truncated ({why}); use a complete checkpoint") from None
    if not isinstance(state, dict):
        raise CheckpointError(f"{path}: expected a dict of weights, got {type(state).__name__}")
    if tensors:
        bad = [k for k, v in state.items() if not isinstance(k, str) or not isinstance(v, torch.Tensor)]
        if bad:
            raise CheckpointError(f"{path}: entries {bad[:3]} are not named tensors; not a model state_dict")
    return state
