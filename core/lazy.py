"""Lazy package exports: a package's public names, each imported from its module at its first use.

    _LAZY = {"CampusMap": "maps.model", "load_map": "maps.loader"}
    __all__ = sorted(_LAZY)
    __getattr__, __dir__ = lazy_exports(__name__, _LAZY)

keeps `import maps` light (networkx, shapely come with the first name used). Keep the table a literal
dict named `_LAZY`: tests/test_import_layers.py reads it as the package's imports.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping


def lazy_exports(module_name: str, table: Mapping[str, str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The module-level `__getattr__` and `__dir__` of package `module_name` for `table` (name -> module)."""

    def __getattr__(name: str) -> object:  # noqa: N807 (the module hook's name)
        if name in table:
            return getattr(importlib.import_module(table[name]), name)
        raise AttributeError(f"module {module_name!r} has no attribute {name!r}")

    def __dir__() -> list[str]:  # noqa: N807
        return sorted({*vars(sys.modules[module_name]), *table})

    return __getattr__, __dir__
