"""Measure the constants of the steady kernels' cost model (:mod:`harmonic.engine.cost`).

``python -m validation.bench.cost [--quick]`` times the three kernels of
:func:`harmonic.engine.steady.steady_batch` (``engine="lapack"``, ``"numpy"``,
``"compiled"``, one thread, the compiled kernel loaded) on chain and dense models
of n = 3 to 80 points over 10^3 to 10^5 lanes (median of repeats, round-robin),
fits the constants of each formula by non-negative least squares in relative
error, times numba's import and the kernel's load in fresh processes, and prints
the constants as the JSON object ``HARMONIC_COST`` accepts, with the measured and
modelled times side by side.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

__all__ = ["chain_model", "dense_model", "measure", "fit", "main"]


def chain_model(n: int, *, seed: int = 0):
    """``(m, C, K, force)`` of a random damped chain of n points, grounded at point 0, driven at point n-1."""
    rng = np.random.default_rng(seed)
    k, c, m = rng.uniform(1e3, 1e5, n), rng.uniform(10, 300, n), rng.uniform(0.1, 5.0, n)
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):
        a, b = i - 1, i
        for X, v in ((K, k[i]), (C, c[i])):
            X[b, b] += v
            if a >= 0:
                X[a, a] += v
                X[a, b] -= v
                X[b, a] -= v
    f = np.zeros(n)
    f[-1] = 200.0
    return m, C, K, f


def dense_model(n: int, *, seed: int = 0):
    """``(m, C, K, force)`` of a random damped network with every pair of points joined, driven at point 0."""
    rng = np.random.default_rng(seed)
    A = rng.uniform(1e2, 1e4, (n, n))
    A = np.triu(A, 1)
    A = A + A.T
    K = np.diag(A.sum(1) + rng.uniform(1e3, 1e4, n)) - A
    C = 0.01 * K
    f = np.zeros(n)
    f[0] = 200.0
    return rng.uniform(0.1, 5.0, n), C, K, f


def _time(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def measure(cases, *, repeats: int = 5):
    """Rows ``(kind, n, lanes, engine, seconds)`` for each case ``(kind, n, lanes)``."""
    from harmonic.engine.elimination import plan_for
    from harmonic.engine.steady import steady_batch

    os.environ["HARMONIC_NUM_THREADS"] = "1"      # and LAPACK one BLAS thread (its path in steady_batch)
    rows = []
    for kind, n, lanes in cases:
        m, C, K, f = (chain_model if kind == "chain" else dense_model)(n)
        w = 2 * np.pi * np.geomspace(1.0, 1000.0, lanes)
        args = (m[None], C[None], K[None], w, f[None])
        for engine in ("lapack", "numpy", "compiled"):
            if engine == "numpy" and kind == "dense" and (n > 80 or (n > 40 and lanes > 2000)):
                continue                     # minutes: clearly never the choice
            steady_batch(*args, engine=engine)          # warm (the compiled kernel loaded)
            rows.append((kind, n, lanes, engine, _time(lambda: steady_batch(*args, engine=engine), repeats),
                         plan_for(K, C, f)))
    return rows


def fit(rows) -> dict:
    """Non-negative least squares (relative error) of each engine's constants to the rows of :func:`measure`."""
    from scipy.optimize import nnls

    from harmonic.engine.cost import plan_counts
    from harmonic.engine.elimination import chunk_size

    feats = {"lapack": ("L0", "L2", "L3"), "numpy": ("N0", "NC", "NF"), "compiled": ("C0", "CF")}
    out = {}
    for engine, names in feats.items():
        A, y = [], []
        for _, _, P, e, t, plan in rows:
            if e != engine:
                continue
            n, E, L, U = plan_counts(plan)
            ops, calls = E + 2 * n + 2 * L + U, 25 + 6 * n + 3 * L + 2 * U
            chunks = -(-P // chunk_size(plan))
            x = {"lapack": [P, P * n * n, P * n**3], "numpy": [1.0, chunks * calls, P * ops],
                 "compiled": [1.0, P * ops]}[engine]
            A.append(np.array(x) / t)
            y.append(1.0)
        coef, _ = nnls(np.array(A), np.array(y))
        out.update({k: float(f"{v:.3g}") for k, v in zip(names, coef)})
    return out


def _fresh(code: str, repeats: int = 3) -> float:
    ts = []
    for _ in range(repeats):
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        ts.append(float(r.stdout.strip().splitlines()[-1]))
    return float(np.median(ts))


def load_costs() -> dict:
    """``LOAD_IMPORT`` (import numba + load the cached kernel) and ``LOAD_KERNEL`` (load only), fresh processes."""
    prep = ("import time, numpy as np; from harmonic.engine import compiled; "
            "from harmonic.engine.steady import steady_batch; ")
    warm = prep + "import numba; compiled._kernel(); print(0)"
    subprocess.run([sys.executable, "-c", warm], check=True, capture_output=True)     # cache filled
    imp = prep + "t = time.perf_counter(); import numba; compiled._kernel(); print(time.perf_counter() - t)"
    ker = prep + "import numba; t = time.perf_counter(); compiled._kernel(); print(time.perf_counter() - t)"
    return {"LOAD_IMPORT": float(f"{_fresh(imp):.3g}"), "LOAD_KERNEL": float(f"{_fresh(ker):.3g}")}


def as_model(kind: str, n: int):
    """A :class:`harmonic.Model` of :func:`chain_model` or :func:`dense_model` (tool mass 0)."""
    from harmonic import Element, Model, Point

    m, C, K, f = (chain_model if kind == "chain" else dense_model)(n)
    ids = [f"p{i + 1}" for i in range(n)]
    elements = []
    for i in range(n):
        ground_k = K[i].sum()                       # row sums: the element to ground
        if abs(ground_k) > 1e-9 * abs(K[i, i]):
            elements.append(Element(("ground", ids[i]), k=float(ground_k), c=float(C[i].sum())))
        for j in range(i + 1, n):
            if K[i, j] != 0:
                elements.append(Element((ids[i], ids[j]), k=float(-K[i, j]), c=float(-C[i, j])))
    drive = ids[int(np.flatnonzero(f)[0])]
    return Model(name=f"{kind}{n}", id=f"{kind}{n}", drive=drive,
                 points=tuple(Point(pid, pid, float(mi)) for pid, mi in zip(ids, m)),
                 elements=tuple(elements), tool_mass=0.0)


def ratios(cases, *, repeats: int = 5):
    """``harmonic.sweep`` (the whole Dataset) vs the benchmark's baseline (stack D, ``np.linalg.solve``).

    Rows ``(model, n, F, sweep s, lapack s, engine)``, medians of ``repeats``
    round-robin calls in this process (whatever numba state it is in).
    """
    import harmonic
    from harmonic.engine.steady import engine_for
    from harmonic.sweep import model_arrays

    rows = []
    for kind, n, F in cases:
        model = harmonic.load(kind) if kind.startswith(("iso", "dong")) else as_model(kind, n)
        m, C, K = model_arrays(model)
        f = np.zeros(model.n)
        f[model.drive_index] = 200.0
        fr = np.geomspace(1.0, 1000.0, F)
        w = 2 * np.pi * fr

        def base():
            W = w[:, None, None]
            return np.linalg.solve(K - W**2 * np.diag(m) + 1j * W * C, f.astype(complex))

        engine = engine_for(m[None], C[None], K[None], w, f[None])
        harmonic.sweep([model], fr, force=200.0, tool_mass=0.0)
        base()
        ta, tb = [], []
        for _ in range(repeats):
            t = time.perf_counter()
            harmonic.sweep([model], fr, force=200.0, tool_mass=0.0)
            ta.append(time.perf_counter() - t)
            t = time.perf_counter()
            base()
            tb.append(time.perf_counter() - t)
        rows.append((kind, model.n, F, float(np.median(ta)), float(np.median(tb)), engine))
    return rows


def main(argv=None) -> int:
    """Run the measurement and print the fitted constants (JSON) and a table of measured vs modelled times."""
    p = argparse.ArgumentParser(prog="python -m validation.bench.cost", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    p.add_argument("--ratios", action="store_true",
                   help="instead: harmonic.sweep vs the batched LAPACK baseline, n = 3 to 80, F = 1e3 to 1e5")
    args = p.parse_args(argv)
    if args.ratios:
        cases = [(k, 0, F) for k in ("iso10068-z", "dong2007-v2") for F in (1000, 10000, 100000)]
        cases += [(k, n, F) for k in ("chain", "dense") for n in (20, 40, 80) for F in (1000, 10000, 100000)
                  if F * n * n <= 2e8]
        print(f"load {os.getloadavg()[0]:.2f}")
        print(f"{'model':>12} {'n':>3} {'F':>7} {'sweep ms':>10} {'lapack ms':>10} {'ratio':>6}  engine")
        for kind, n, F, a, b, e in ratios(cases, repeats=3 if args.quick else 5):
            print(f"{kind:>12} {n:>3} {F:>7} {a * 1e3:10.2f} {b * 1e3:10.2f} {b / a:6.2f}  {e}", flush=True)
        print(f"load {os.getloadavg()[0]:.2f}")
        return 0
    sizes = (3, 4, 20, 80) if args.quick else (3, 4, 8, 20, 40, 80)
    lanes = (1000, 10000) if args.quick else (1000, 10000, 100000)
    cases = [(kind, n, P) for kind in ("chain", "dense") for n in sizes for P in lanes
             if not (kind == "dense" and n >= 40 and P > 10000)]
    cases += [("dense", n, 1000) for n in (120, 160, 200)]       # where LAPACK takes over
    print(f"load {os.getloadavg()[0]:.2f}", file=sys.stderr)
    rows = measure(cases, repeats=3 if args.quick else 5)
    c = fit(rows) | load_costs()
    print(json.dumps(c))
    os.environ["HARMONIC_COST"] = json.dumps(c)
    from harmonic.engine.cost import estimate

    print(f"{'model':>10} {'n':>3} {'lanes':>7} {'engine':>9} {'measured ms':>12} {'model ms':>9}")
    for kind, n, P, e, t, plan in rows:
        est = estimate(plan, P)[e] - (c["LOAD_IMPORT"] if e == "compiled" and "numba" not in sys.modules else 0)
        print(f"{kind:>10} {n:>3} {P:>7} {e:>9} {t * 1e3:12.3f} {est * 1e3:9.3f}")
    print(f"load {os.getloadavg()[0]:.2f}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
