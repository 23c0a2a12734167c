"""Public names imported on first use (PEP 562), for a package whose ``__init__`` must stay light: the
names are listed with the module each lives in, and a submodule is reached as an attribute too."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: Mapping[str, str], namespace: dict, public: list[str]):
    """``(__getattr__, __dir__)`` for the package ``package`` whose module globals are ``namespace``:
    ``exports`` maps each public name to its submodule (imported when the name is first used, the value
    then cached in ``namespace``); any other name that is a submodule is imported; ``public`` is ``__all__``."""

    def __getattr__(name: str):
        if name in exports:
            value = getattr(importlib.import_module(f".{exports[name]}", package), name)
            namespace[name] = value
            return value
        try:
            return importlib.import_module(f".{name}", package)
        except ModuleNotFoundError as err:
            if err.name != f"{package}.{name}":
                raise
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None

    def __dir__() -> list[str]:
        return sorted({*namespace, *public})

    getter: Callable = __getattr__
    return getter, __dir__
