"""harmonic: closed-form harmonic response and RMS power distribution of hand-arm models.

The public API is re-exported here, lazily (PEP 562), so that ``import harmonic``
and ``harmonic --help`` stay fast; each concept lives in its own module
(``model``, ``catalog``, ``assemble``, ``solve``, ``power``, ``window``,
``sweep``, ``compare``).

Examples
--------
>>> import harmonic
>>> harmonic.load("iso10068-z").n
3
"""

from importlib import import_module

from ._version import __version__

#: public name -> module that defines it
_EXPORTS = {
    "PAPER": "catalog", "REFERENCE": "catalog", "load": "catalog", "names": "catalog",
    "compare": "compare", "resonances": "compare",
    "HarmonicError": "errors", "ModelError": "errors",
    "Element": "model", "Model": "model", "Point": "model",
    "PAPER_FREQUENCIES": "sweep", "sweep": "sweep",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name):
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'harmonic' has no attribute {name!r}") from None
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
