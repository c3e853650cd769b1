"""Packages whose public names are imported on first use, so that a command imports only what
it needs (`calib --help` none of jax, scipy or matplotlib):

    # at the end of a package's __init__.py
    lazy(__name__, {"fit": ".fit", "Fit": ".fit", "solve": ".solve.least_squares"})

`from calib import fit` and `calib.fit(...)` import calib/fit.py then, and give the function,
as an eager `from .fit import fit` did. Where a name is also a submodule's (calib.fit,
calib.solve.jacobian), the import system binds the submodule to the package's attribute when
it first loads it; the package keeps the exported name instead.
"""

from __future__ import annotations

import importlib
import sys
import types


class LazyPackage(types.ModuleType):
    """A package module whose `_exports` ({name: module, relative to the package}) are
    imported on first access."""

    def __getattr__(self, name):
        exports = self.__dict__.get("_exports", {})
        if name.startswith("__"):
            raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")
        if name not in exports:
            try:  # a submodule not imported yet (calib.tables, ...)
                return importlib.import_module(f"{self.__name__}.{name}")
            except ModuleNotFoundError as e:
                if e.name != f"{self.__name__}.{name}":
                    raise
                raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(exports[name], self.__name__), name)
        super().__setattr__(name, value)
        return value

    def __setattr__(self, name, value):
        exported = self.__dict__.get("_exports", {})
        if (name in exported and isinstance(value, types.ModuleType)
                and value.__name__ == f"{self.__name__}.{name}"):
            return  # a submodule of the exported name's: the package keeps the name
        super().__setattr__(name, value)

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.__dict__.get("_exports", {})))


def lazy(package: str, exports: dict) -> None:
    """Make `package` (a module name in sys.modules) import `exports` on first use."""
    module = sys.modules[package]
    module.__class__ = LazyPackage
    module.__dict__["_exports"] = dict(exports)
