"""Benchmark section: accuracy of the steady kernels and of the other libraries against ``np.linalg.solve``.

For every catalog model, over log-spaced frequencies from 0.1 Hz to 10 kHz: the
maximum relative deviation ``|Z - Z_ref| / |Z_ref|`` (over points and
frequencies) of the compiled kernel, the numpy kernel, python-control's
``frequency_response`` and scipy.signal's transfer-function route from the
batched ``np.linalg.solve`` reference, and of the kernels and the reference from
the reference after one step of iterative refinement with the residual in
extended precision (``np.longdouble``), which shows which double-precision
solver is closer to the exact answer.

Section interface of :mod:`validation.benchmark`: :func:`run` and :func:`render`.

Examples
--------
``run(quick=True, sizes=TINY)`` takes a few seconds (``tests/test_bench.py``). One
refinement step of an exact solution leaves it exact:

>>> m, C, K, w, f = np.array([2.0]), np.array([[3.0]]), np.array([[50.0]]), np.array([4.0]), np.array([10.0])
>>> Z = np.array([[10.0 / (50.0 - 16.0 * 2.0 + 12.0j)]])
>>> bool(np.allclose(refined(m, C, K, w, f, Z), Z, rtol=1e-15))
True
"""

from __future__ import annotations

import numpy as np

from .tools import baseline, control_route, env, kernel, load, scipy_tf, systems

__all__ = ["run", "render", "SIZES", "TINY", "TITLE", "refined"]

TITLE = "Accuracy"

SIZES = {"full": {"npoints": 20001}, "quick": {"npoints": 2001}}

#: For tests.
TINY = {"npoints": 301}


def refined(m, C, K, w, f, Z):
    """One step of iterative refinement of ``Z`` with the residual in extended precision (np.longdouble)."""
    from harmonic.engine.steady import dynamic_stiffness

    L = np.longdouble
    wl = w.astype(L)[:, None, None]
    D = K.astype(L) - wl**2 * np.diag(m).astype(L) + 1j * wl * C.astype(L)
    r = f.astype(L) - np.einsum("fij,fj->fi", D, Z.astype(np.clongdouble))
    return Z + np.linalg.solve(dynamic_stiffness(m, C, K, w), r.astype(complex)[..., None])[..., 0]


def run(*, quick: bool, sizes: dict | None = None, log=print) -> dict:
    """The deviations of every catalog model (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    from harmonic.catalog import names
    from harmonic.engine.compiled import available
    from harmonic.engine.steady import steady_response

    npoints = dict(sizes or SIZES["quick" if quick else "full"])["npoints"]
    log(f"  accuracy: {npoints:,} frequencies 0.1 Hz-10 kHz, every catalog model", flush=True)
    freq = np.geomspace(0.1, 1e4, npoints)
    w = 2 * np.pi * freq
    rows = []
    for system in systems(names()):
        name, m, C, K, f = system
        ref = baseline([system], w)[0]
        fine = refined(m, C, K, w, f, ref)

        def dev(Z, R=ref, mask=slice(None)):
            return float(np.max(np.abs(Z[mask] - R[mask]) / np.abs(R[mask])))

        fast = kernel([system], w)[0]
        if available():
            with env("HARMONIC_ENGINE", "numba"):
                comp = steady_response(m, C, K, w, f)[0]
        else:                                                # pragma: no cover - numba missing
            comp = np.full_like(ref, np.nan)
        tf = scipy_tf([system], w)[0]
        rows.append({"model": name, "compiled": dev(comp), "compiled_refined": dev(comp, fine),
                     "harmonic": dev(fast), "harmonic_refined": dev(fast, fine), "lapack_refined": dev(ref, fine),
                     "control": dev(control_route([system], w)[0]), "scipy_100": dev(tf, mask=freq <= 100),
                     "scipy_1k": dev(tf, mask=freq <= 1e3), "scipy_10k": dev(tf)})
    return {"npoints": npoints, "rows": rows, "load": load()}


def render(result: dict) -> str:
    """The section's Markdown (heading ``## Accuracy``)."""
    return "\n".join([
        f"## {TITLE}",
        "",
        f"Maximum relative deviation `|Z - Z_ref| / |Z_ref|` over the points and {result['npoints']:,} log-spaced "
        "frequencies from 0.1 Hz to 10 kHz; `Z_ref` is the batched `np.linalg.solve` reference. 'refined' is the "
        "reference after one step of iterative refinement with the residual in extended precision (`np.longdouble`), "
        "to show which of the two double-precision solvers is closer to the exact answer.",
        "",
        "| model | compiled kernel vs ref | compiled vs refined | numpy kernel vs ref | numpy kernel vs refined | "
        "np.linalg.solve vs refined | python-control vs ref | scipy TF vs ref (<= 100 Hz) | (<= 1 kHz) | (<= 10 kHz) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *(f"| {r['model']} | {r['compiled']:.1e} | {r['compiled_refined']:.1e} | {r['harmonic']:.1e} | "
          f"{r['harmonic_refined']:.1e} | {r['lapack_refined']:.1e} | {r['control']:.1e} | {r['scipy_100']:.1e} | "
          f"{r['scipy_1k']:.1e} | {r['scipy_10k']:.1e} |" for r in result["rows"]),
    ]) + "\n"
