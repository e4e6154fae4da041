"""Which steady kernel to run: a cost model in the size of the system and of the batch.

Three kernels give the same complex amplitudes (to about 1e-13):

- ``"lapack"``: batched ``np.linalg.solve`` of the stacked dynamic stiffness
  (LU with partial pivoting, dense ``O(n^3)`` per lane, one LAPACK call per
  chunk of lanes, the chunks over the kernel threads with one BLAS thread each);
- ``"numpy"``: the elementwise symmetric elimination of
  :mod:`harmonic.engine.elimination` (one numpy call per entry operation and chunk:
  a fixed cost per call, then memory speed; structural zeros skipped);
- ``"compiled"``: the same elimination fused with the powers in one compiled loop
  (:mod:`harmonic.engine.compiled`); numba must be imported and the cached kernel
  loaded first (about 0.4 s in a fresh process), which is part of its cost.

For a plan (:class:`~harmonic.engine.elimination.EliminationPlan`) with ``E`` stored
entries, ``L`` multipliers and ``U`` Schur updates, and ``P`` lanes (frequencies
times parameter sets), the model is, in seconds,

    lapack    P (L0 + L2 n^2 + L3 n^3)
    numpy     N0 + chunks(P) * calls(plan) * NC + P * ops(plan) * NF
    compiled  load + C0 + P * ops(plan) * CF

with ``calls = 5 + 6 n + L + 2 U + 2 L + 20`` (the numpy operations per chunk of
:func:`harmonic.engine.elimination._eliminate` and of the powers) and
``ops = E + n + L + U + L + n`` (complex multiply-adds per lane).
:func:`choose` takes the cheapest. ``load`` is :data:`LOAD_IMPORT` while numba is
not imported, :data:`LOAD_KERNEL` while the kernel is not loaded, else 0.

The constants were measured with ``python -m validation.bench.cost --quick`` (which
fits them by non-negative least squares, in relative error, to timings of random chain
and dense models, n = 3, 4, 20, 80, P = 10^3 and 10^4 lanes, and dense n = 120, 160,
200 at 10^3 lanes, median of 3 round-robin repeats, one thread and one BLAS thread;
numba's import and the kernel's load timed in fresh processes) on the project's
2-core Xeon VM (Python 3.11, numpy with OpenBLAS), load average about 4 (shared with
other jobs). LAPACK's time per lane grows about as n^2 over n = 3 to 200 (these
matrices are too small for its blocked n^3 kernels to dominate), the compiled
kernel's as its operation count (n^3 / 6 for dense models): LAPACK takes over from
about n = 100 on dense models (measured: 1.3x faster at n = 120, 2.1x at 160, 3.6x
at 200), never on chains. A run at load 4 to 10 gave constants 1.5 to 5 times
larger but nearly the same choices; what matters is their ratios. A machine that
differs much can re-run it and set ``HARMONIC_COST`` (a JSON object of constants) to
its output.
"""

from __future__ import annotations

import json
import math
import os
import sys
from functools import lru_cache

from ..errors import HarmonicError

__all__ = ["CONSTANTS", "constants", "estimate", "choose", "plan_counts"]

#: Measured constants [s] (see the module docstring); ``HARMONIC_COST`` overrides any of them.
CONSTANTS = {
    "L0": 2.88e-07,        # LAPACK per lane: call, pivoting
    "L2": 2.75e-08,        # per lane and n^2 (building D, the LU of these small matrices)
    "L3": 0.0,             # per lane and n^3 (absorbed by L2 up to n = 200 in the fit)
    "N0": 1.05e-04,        # numpy elimination per call (set-up, workspace, powers)
    "NC": 0.0,             # per numpy operation and chunk (absorbed by N0 and NF in the fit)
    "NF": 9.19e-09,        # per complex multiply-add and lane
    "C0": 1.49e-04,        # compiled kernel per call (arguments, threads)
    "CF": 1.59e-09,        # per complex multiply-add and lane, one thread
    "LOAD_IMPORT": 0.314,  # import numba and load the cached kernel in a fresh process
    "LOAD_KERNEL": 0.0032,  # load the cached kernel, numba already imported
}


@lru_cache(maxsize=4)
def _override(text: str) -> dict:
    try:
        values = json.loads(text)
        if not isinstance(values, dict) or not all(isinstance(v, (int, float)) for v in values.values()):
            raise ValueError
    except ValueError:
        raise HarmonicError(f"HARMONIC_COST must be a JSON object of numbers, got {text!r}") from None
    unknown = sorted(set(values) - set(CONSTANTS))
    if unknown:
        raise HarmonicError(f"HARMONIC_COST: unknown constant {unknown[0]!r}; known: {', '.join(CONSTANTS)}")
    return {**CONSTANTS, **{k: float(v) for k, v in values.items()}}


def constants() -> dict:
    """The constants in use: :data:`CONSTANTS`, updated from ``HARMONIC_COST`` if set.

    Examples
    --------
    >>> constants()["LOAD_IMPORT"] > 0
    True
    """
    text = os.environ.get("HARMONIC_COST", "").strip()
    return _override(text) if text else CONSTANTS


def plan_counts(plan) -> tuple[int, int, int, int]:
    """``(n, E, L, U)``: points, stored entries, multipliers and Schur updates of a plan.

    Examples
    --------
    >>> import numpy as np
    >>> from harmonic.engine.elimination import make_plan
    >>> chain = np.eye(3, dtype=bool) | np.eye(3, k=1, dtype=bool) | np.eye(3, k=-1, dtype=bool)
    >>> plan_counts(make_plan(chain, [False, False, True]))
    (3, 5, 2, 2)
    """
    n = len(plan.order)
    L = sum(len(t) for _, t in plan.steps)
    U = sum(len(t) * (len(t) + 1) // 2 for _, t in plan.steps)
    return n, len(plan.stored), L, U


#: Whether :mod:`harmonic.engine.compiled` has loaded its kernel (it calls :func:`kernel_loaded`).
_LOADED = [False]


def kernel_loaded() -> None:
    """Record that the compiled kernel is loaded (called by :mod:`harmonic.engine.compiled`): no load cost is left."""
    _LOADED[0] = True


def _load_cost(c: dict) -> float:
    if "numba" not in sys.modules:
        return c["LOAD_IMPORT"]
    return 0.0 if _LOADED[0] else c["LOAD_KERNEL"]


def estimate(plan, lanes: int, *, chunk: int | None = None) -> dict[str, float]:
    """Estimated seconds of each kernel for ``lanes`` lanes of a plan (the formulas of the module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> from harmonic.engine.elimination import make_plan
    >>> chain = np.eye(4, dtype=bool) | np.eye(4, k=1, dtype=bool) | np.eye(4, k=-1, dtype=bool)
    >>> t = estimate(make_plan(chain, [False, False, False, True]), 1000)
    >>> sorted(t)
    ['compiled', 'lapack', 'numpy']
    """
    from .elimination import chunk_size

    c = constants()
    n, E, L, U = plan_counts(plan)
    ops = E + 2 * n + 2 * L + U
    calls = 25 + 6 * n + 3 * L + 2 * U
    chunks = math.ceil(lanes / (chunk or chunk_size(plan)))
    return {
        "lapack": lanes * (c["L0"] + c["L2"] * n * n + c["L3"] * n**3),
        "numpy": c["N0"] + chunks * calls * c["NC"] + lanes * ops * c["NF"],
        "compiled": _load_cost(c) + c["C0"] + lanes * ops * c["CF"],
    }


#: Seconds the compiled kernel would have saved so far had numba been loaded (see :func:`choose`).
_REGRET = [0.0]


def choose(plan, lanes: int, *, compiled: bool = True, numpy: bool = True) -> str:
    """The cheapest kernel for ``lanes`` lanes of ``plan``: ``"lapack"``, ``"numpy"`` or ``"compiled"``.

    ``compiled=False`` (numba missing, ``HARMONIC_ENGINE=numpy``, more than one
    forced point) or ``numpy=False`` (no elimination possible, e.g. a
    non-symmetric matrix) leave those out.

    Loading numba is a one-time cost, so a session of many calls that are each
    too small to pay for it would never load it. The choice is therefore a
    ski rental: each call that runs another kernel although the loaded compiled
    kernel would have been faster adds the difference to a running regret; once
    the regret reaches :data:`PRELOAD` (a quarter) of the load cost, numba is
    loaded (:data:`PRELOAD` = 1: within twice the best choice made with
    hindsight), and a single small call (``harmonic sweep --variants all``)
    never imports numba. A paper-size session of sweeps of 5 x 10^5 frequencies
    runs its first three calls on the numpy kernel and loads numba in the
    fourth. Loading earlier (at a quarter of the load cost: the compiled kernel
    from the first call) was measured and not kept: six such sweeps in a fresh
    process took 4.51 s against 4.60 s (medians of 7 interleaved processes, load
    4-5; the load, 0.3-1.6 s, is mostly numba's import, which cannot be made
    cheaper here), and a session of three calls pays the load for nothing.

    Examples
    --------
    A paper-size model at 1000 frequencies in a fresh process: numba's import
    would cost more than the whole sweep.

    >>> import numpy as np
    >>> from harmonic.engine.elimination import make_plan
    >>> chain = np.eye(4, dtype=bool) | np.eye(4, k=1, dtype=bool) | np.eye(4, k=-1, dtype=bool)
    >>> choose(make_plan(chain, [False, False, False, True]), 1000, compiled=False)
    'numpy'
    """
    t = estimate(plan, lanes)
    load = _load_cost(constants())
    if not compiled:
        t.pop("compiled")
    if not numpy:
        t.pop("numpy")
    best = min(t, key=t.get)
    if compiled and best != "compiled" and load > 0:
        saving = t[best] - (t["compiled"] - load)
        if saving > 0:
            _REGRET[0] += saving
            if _REGRET[0] >= PRELOAD * load:
                _REGRET[0] = 0.0
                return "compiled"
    return best


#: The fraction of the load cost the regret must reach before numba is loaded (see :func:`choose`).
PRELOAD = 1.0
