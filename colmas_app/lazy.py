"""Lazy package attributes (PEP 562): names a package exports, imported from their modules on first use.

A package that re-exports heavy modules (networkx, rasterio, matplotlib behind them) uses it so that
importing the package, or any light module inside it, stays cheap::

    __getattr__ = lazy_attributes(__name__, {"load_dem": "colmas_app.terrain.dem"})
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_attributes"]


def lazy_attributes(package: str, where: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package`` that imports each name of ``where`` (name → module) when it
    is first asked for and keeps it in the package's namespace."""
    namespace = vars(sys.modules[package])

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    return __getattr__
