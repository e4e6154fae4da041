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

The modules named after the function they define (``sweep``, ``compare``,
``study``, ``montecarlo``, ``sensitivity``, ``responses``, ``respond``) are
callable: ``harmonic.sweep(...)`` calls :func:`harmonic.sweep.sweep`, while
``import harmonic.sweep as m`` gives the module and ``help(harmonic.sweep)``
its documentation, the function's included.

Examples
--------
>>> import harmonic
>>> harmonic.load("iso10068-z").n
3
>>> callable(harmonic.sweep), harmonic.sweep.__name__, harmonic.io.__name__
(True, 'harmonic.sweep', 'harmonic.io')
>>> float(harmonic.sweep("iso10068-z", [16.0]).total.squeeze()) > 0
True
"""

from __future__ import annotations

import importlib
import importlib.util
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
    "fit": "fit", "FitResult": "fit", "FitWarning": "fit", "save_model": "io.model",
    "with_glove": "glove", "glove_transmissibility": "glovetr",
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
    "fit", "FitResult", "FitWarning", "save_model", "with_glove", "glove_transmissibility",
    "Recording", "weight", "exposure", "spectrum",
]


def __getattr__(name: str):
    """Import a public name's module, or a submodule, on first access (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is not None:
        value = importlib.import_module(f"{__name__}.{module}")
        if name != module:                                    # a name defined in a module (not the module itself)
            value = getattr(value, name)
        globals()[name] = value                       # later accesses do not come here
        return value
    if not name.startswith("_") and name.isidentifier() and importlib.util.find_spec(f"{__name__}.{name}"):
        return importlib.import_module(f"{__name__}.{name}")   # the import system sets the attribute
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: Submodules that are part of the public API (listed by ``dir(harmonic)``); the others (the command line,
#: the report generators, helpers) are reached by their full name, e.g. ``harmonic.cli``.
_PUBLIC_MODULES = ("assemble", "catalog", "contract", "engine", "errors", "excitation", "io", "model", "plot", "quantities",
                   "weighting")

#: The modules named after the function they define: callable (:class:`_CallableModule`).
_CALLABLE = tuple(name for name, module in _EXPORTS.items() if name == module)


def __dir__() -> list[str]:
    """The public names and the public submodules (without importing them)."""
    return sorted({n for n in globals() if n.startswith("__")} | set(__all__) | set(_PUBLIC_MODULES))


class _CallableModule(types.ModuleType):
    """A module named after the function it defines, callable as that function.

    ``harmonic.sweep(...)`` is ``harmonic.sweep.sweep(...)``; the module keeps its
    own documentation (``help(harmonic.sweep)`` shows the module docstring and the
    function's), :func:`inspect.signature` gives the function's signature, and it
    pickles by name (dask ships it to workers as the module).
    """

    def __call__(self, *args, **kwargs):
        return getattr(self, self.__name__.rpartition(".")[2])(*args, **kwargs)

    @property
    def __signature__(self):
        import inspect

        return inspect.signature(getattr(self, self.__name__.rpartition(".")[2]))

    def __reduce__(self):
        return importlib.import_module, (self.__name__,)


class _Package(types.ModuleType):
    """The package's module type: a submodule named like the function it defines becomes callable when imported.

    ``harmonic.sweep``, ``harmonic.compare``, ``harmonic.study``, ``harmonic.montecarlo``,
    ``harmonic.sensitivity``, ``harmonic.responses``, ``harmonic.respond``, ``harmonic.exposure`` and
    ``harmonic.spectrum`` are
    modules that define a function of the same name. When such a module is first
    imported (by any code, e.g. ``harmonic.compare`` importing :mod:`harmonic.sweep`),
    the import system sets it as an attribute of the package; its type then
    becomes :class:`_CallableModule`, so that ``harmonic.sweep(...)`` calls the function.
    """

    def __setattr__(self, name: str, value) -> None:
        if name in _CALLABLE and type(value) is types.ModuleType:
            value.__class__ = _CallableModule
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
