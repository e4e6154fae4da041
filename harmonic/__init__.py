"""harmonic: closed-form harmonic response and RMS power distribution of hand-arm models.

The public API is available here; each concept lives in its own module
(``model``, ``catalog``, ``assemble``, ``engine``, ``sweep``, ``compare``, ``io``,
``plot``, ...). The package loads lazily (PEP 562): ``import harmonic`` imports
only :mod:`harmonic.errors` and the version, and each name (``harmonic.sweep``,
``harmonic.load``, ...) or submodule (``harmonic.io``, ``harmonic.plot``, ...)
imports its module the first time it is used, so ``import harmonic`` and
``harmonic --help`` do not pay for numpy, xarray or pandas. matplotlib,
scipy.integrate, dask and numba are imported only by the functions that use
them.

Examples
--------
>>> import harmonic
>>> harmonic.load("iso10068-z").n
3
>>> callable(harmonic.sweep), harmonic.io.__name__
(True, 'harmonic.io')
"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import sys
import types

from ._version import __version__
from .errors import HarmonicError, ModelError

#: Public name -> the submodule that defines it (imported on first access).
_EXPORTS = {
    "PAPER": "catalog", "REFERENCE": "catalog", "load": "catalog", "names": "catalog",
    "Element": "model", "Model": "model", "Point": "model",
    "PAPER_FREQUENCIES": "sweep", "sweep": "sweep",
    "compare": "compare", "resonances": "compare",
    "study": "study",
    "montecarlo": "montecarlo", "montecarlo_summary": "montecarlo", "montecarlo_stats": "montecarlo",
    "sensitivity": "sensitivity",
    "responses": "responses", "balance": "responses", "element_segments": "quantities",
    "respond": "respond", "Sine": "excitation", "Periodic": "excitation", "PulseTrain": "excitation",
    "RandomBands": "excitation", "wh": "weighting", "daily_exposure": "weighting",
    "prepare_window": "engine.window", "WindowModel": "engine.window",
    "Recording": "recording", "weight": "digital", "exposure": "exposure", "spectrum": "spectrum",
}

__all__ = [
    "__version__", "PAPER", "REFERENCE", "PAPER_FREQUENCIES",
    "load", "names", "sweep", "compare", "resonances",
    "HarmonicError", "ModelError", "Element", "Model", "Point",
    "study", "montecarlo", "montecarlo_summary", "montecarlo_stats", "sensitivity",
    "responses", "balance", "element_segments",
    "respond", "Sine", "Periodic", "PulseTrain", "RandomBands", "wh", "daily_exposure",
    "prepare_window", "WindowModel",
    "Recording", "weight", "exposure", "spectrum",
]


def __getattr__(name: str):
    """Import a public name's module, or a submodule, on first access (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
        globals()[name] = value                       # later accesses do not come here
        return value
    if not name.startswith("_") and name.isidentifier() and importlib.util.find_spec(f"{__name__}.{name}"):
        return importlib.import_module(f"{__name__}.{name}")   # the import system sets the attribute
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The public names and the public submodules (without importing them)."""
    submodules = {m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")}
    return sorted({n for n in globals() if n.startswith("__")} | set(__all__) | submodules)


class _Package(types.ModuleType):
    """The package's module type: a submodule named like the function it exports stays behind the function.

    ``harmonic.sweep``, ``harmonic.compare``, ``harmonic.study``,
    ``harmonic.montecarlo``, ``harmonic.sensitivity``, ``harmonic.responses``, ``harmonic.respond``,
    ``harmonic.exposure`` and ``harmonic.spectrum`` are functions, defined in
    modules of the same names. When such a module is first imported (by any
    code, e.g. ``harmonic.compare`` importing :mod:`harmonic.sweep`), the import
    system sets it as an attribute of the package; this keeps the function there
    instead, as the eager ``from .sweep import sweep`` used to.
    """

    def __setattr__(self, name: str, value) -> None:
        if isinstance(value, types.ModuleType) and _EXPORTS.get(name) == name and hasattr(value, name):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
