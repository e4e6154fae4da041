"""harmonic: closed-form harmonic response and RMS power distribution of hand-arm models.

The public API is re-exported here; each concept lives in its own module
(``model``, ``catalog``, ``assemble``, ``solve``, ``power``, ``window``,
``sweep``, ``compare``). matplotlib, scipy.integrate and dask are imported only
by the functions that use them.

Examples
--------
>>> import harmonic
>>> harmonic.load("iso10068-z").n
3
"""

from ._version import __version__
from .catalog import PAPER, REFERENCE, load, names
from .errors import HarmonicError, ModelError
from .model import Element, Model, Point
from .sweep import PAPER_FREQUENCIES, sweep
from .compare import compare, resonances  # noqa: E402  (after sweep: compare uses it)
from .study import study
from .montecarlo import montecarlo, montecarlo_summary
from .sensitivity import sensitivity

__all__ = [
    "__version__", "PAPER", "REFERENCE", "PAPER_FREQUENCIES",
    "load", "names", "sweep", "compare", "resonances",
    "HarmonicError", "ModelError", "Element", "Model", "Point",
    "study", "montecarlo", "montecarlo_summary", "sensitivity",
]
