"""Modules imported at their first use, not when railvib is: ``from .lazy import xr``.

xarray (with pandas: 0.44 s of a cold ``railvib run`` on a slow machine) is needed only once a run's results are
built. Imported lazily, it can be imported in a thread while the compiled steps run (``railvib.cli.WRITE_IMPORTS``).
"""

from __future__ import annotations

import importlib
from types import ModuleType


class Lazy(ModuleType):
    """A stand-in for the module ``name``, imported at the first attribute asked of it; then the module's attributes
    are the stand-in's own (a plain attribute lookup), and it pickles as the module itself, by name.

    The attributes are those of the module at that first use: one set on the module later (not on its classes, which
    are the module's own objects) is not seen through the stand-in, nor one set on the stand-in by the module."""

    def __getattr__(self, attribute: str):
        module = importlib.import_module(self.__name__)
        self.__dict__.update(module.__dict__)
        return getattr(module, attribute)

    def __reduce__(self):
        return importlib.import_module, (self.__name__,)


xr = Lazy("xarray")
