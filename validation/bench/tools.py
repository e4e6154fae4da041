"""Tools shared by the benchmark sections: timings, round-robin repeats, subprocesses, the systems, the baselines.

Every section of :mod:`validation.benchmark` (``validation/bench/*.py``) times its
items with :func:`measure` or :func:`interleaved` (median of the repeats, wall
and CPU time) and states each figure as a ratio to a baseline timed in the same
run. :data:`REPEATS` is set by ``harmonic bench --repeats``; :func:`repeats`
gives a section its count.

Examples
--------
>>> t = measure("noop", "nothing", 1, lambda: None, 3)
>>> len(t.wall), t.median >= 0, ms(0.0123)
(3, True, '12.3')
"""

from __future__ import annotations

import contextlib
import cProfile
import ctypes
import os
import pstats
import statistics
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["ROOT", "F0", "REPEATS", "repeats", "Timing", "measure", "interleaved", "release_memory", "env",
           "run_python", "subprocess_env", "profile", "ms", "rate", "load", "systems", "chain_model",
           "model_systems", "state_space", "baseline", "control_route", "scipy_tf", "solve_only", "kernel"]

ROOT = Path(__file__).resolve().parents[2]     # the repository (validation/bench/tools.py)

#: Force amplitude of the benchmark's systems [N] (the paper's F0).
F0 = 200.0

#: Repeats per item set by ``harmonic bench --repeats`` (None: each section's default).
REPEATS: int | None = None


def repeats(default: int, *, quick: bool) -> int:
    """The repeat count of an item: ``--repeats`` if given, else ``default``; at most 3 in a quick run.

    Examples
    --------
    >>> repeats(7, quick=False), repeats(7, quick=True)
    (7, 3)
    """
    n = REPEATS if REPEATS is not None else default
    return max(1, min(n, 3) if quick else n)


@dataclass
class Timing:
    """Wall-clock and CPU times [s] of the repeats of one benchmark item."""

    label: str
    work: str
    points: int
    wall: list = field(default_factory=list)
    cpu: list = field(default_factory=list)
    note: str = ""
    ref: "Timing | None" = None     # the baseline of this row's ratio (default: the section's)

    @property
    def median(self) -> float:
        """Median wall time [s] (NaN if not run)."""
        return statistics.median(self.wall) if self.wall else float("nan")

    @property
    def cpu_median(self) -> float:
        """Median CPU time of this process [s] (NaN if not run)."""
        return statistics.median(self.cpu) if self.cpu else float("nan")

    @property
    def rate(self) -> float:
        """Points per second at the median wall time."""
        return self.points / self.median if self.wall else float("nan")


def _time_once(t: Timing, fn) -> None:
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    t.wall.append(time.perf_counter() - w0)
    t.cpu.append(time.process_time() - c0)


def measure(label: str, work: str, points: int, fn, repeats: int, *, warmup: bool = True, note: str = "") -> Timing:
    """Time ``fn()`` ``repeats`` times (after one warm-up call unless ``warmup`` is False)."""
    if warmup:
        fn()
    t = Timing(label, work, points, note=note)
    for _ in range(max(int(repeats), 1)):
        _time_once(t, fn)
    return t


def release_memory() -> None:
    """Give the freed heap memory back to the OS (glibc ``malloc_trim``; elsewhere a no-op).

    Before a call, this makes every array the call allocates fresh memory that
    page-faults on first write (the "cold" rows), instead of memory that an
    earlier call freed and the allocator kept.

    Examples
    --------
    >>> release_memory()
    """
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass


def interleaved(timings: list[Timing], fns: list, repeats: int, *, cold: bool = False,
                warmup: bool = True) -> list[Timing]:
    """Time several items round-robin (one warm-up each), so that every item sees the same machine state.

    ``cold``: :func:`release_memory` before every timed call.

    Examples
    --------
    >>> a, b = interleaved([Timing("a", "", 1), Timing("b", "", 1)], [lambda: None, lambda: None], 2)
    >>> len(a.wall), len(b.wall)
    (2, 2)
    """
    if warmup:
        for fn in fns:
            fn()
    for _ in range(max(int(repeats), 1)):
        for t, fn in zip(timings, fns):
            if cold:
                release_memory()
            _time_once(t, fn)
    return timings


@contextlib.contextmanager
def env(name: str, value: str):
    """Environment variable ``name=value`` inside the block (restored after)."""
    old = os.environ.get(name)
    os.environ[name] = value
    try:
        yield
    finally:
        if old is None:
            del os.environ[name]
        else:
            os.environ[name] = old


def subprocess_env(extra: dict | None = None) -> dict:
    """This environment with the repository first on ``PYTHONPATH`` (children run this tree's code)."""
    out = dict(os.environ)
    out["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [out.get("PYTHONPATH")])])
    return out | (extra or {})


def run_python(args: list[str], *, extra_env: dict | None = None, check: bool = False,
               cwd: str | os.PathLike | None = None) -> subprocess.CompletedProcess:
    """``python ARGS`` in a fresh interpreter (this one's executable), output captured, 15 min at most."""
    return subprocess.run([sys.executable, *args], cwd=cwd or ROOT, env=subprocess_env(extra_env),
                          capture_output=True, text=True, timeout=900, check=check)


def profile(fn, top: int = 10, runs: int = 3) -> list[tuple[str, int, float]]:
    """(function, calls, own time [ms]) per call of ``fn``: the ``top`` entries, profiled over ``runs`` calls."""
    fn()
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(runs):
        fn()
    prof.disable()
    rows = []
    for (file, line, name), (_, calls, tottime, _, _) in pstats.Stats(prof).stats.items():
        where = f"{Path(file).name}:{line}({name})" if line else name
        rows.append((where, calls // runs, 1e3 * tottime / runs))
    return sorted(rows, key=lambda r: -r[2])[:top]


def ms(s: float) -> str:
    """Seconds as milliseconds for a table (``-`` for NaN)."""
    return "-" if s != s else f"{1e3 * s:,.1f}"


def rate(r: float) -> str:
    """A rate for a table, 3 significant digits (``-`` for NaN)."""
    return "-" if r != r else f"{r:,.3g}"


def load() -> float:
    """The 1-minute load average (NaN where the OS has none)."""
    try:
        return os.getloadavg()[0]
    except OSError:                                   # pragma: no cover - not on Linux
        return float("nan")


# ----------------------------------------------------------------------------- systems and baselines


def model_systems(models, names=None) -> list[tuple]:
    """``(name, m, C, K, f)`` of each Model (named ``names``, default its name), the tool mass and F0 on the drive."""
    from harmonic.sweep import model_arrays

    out = []
    for model, name in zip(models, names or [model.name for model in models]):
        m, C, K = model_arrays(model)
        f = np.zeros(model.n)
        f[model.drive_index] = F0
        out.append((name, m, C, K, f))
    return out


def systems(names=None) -> list[tuple]:
    """``(name, m, C, K, f)`` of the paper's five systems (or of the catalog ``names``), named as in the catalog."""
    from harmonic.catalog import PAPER, load as load_model

    names = list(names or PAPER)
    return model_systems([load_model(name) for name in names], names)


def chain_model(n: int, *, dense: bool = False):
    """A grounded chain of ``n`` points driven at its free end; ``dense``: every pair of points coupled too.

    Masses 1-2 kg, neighbours k = 2e4 N/m, c = 20 N s/m; in the dense model each
    further pair (i, j) k = 1e3/|i - j| N/m, c = 1 N s/m (an 80-point dense model has
    3160 elements). A test system for the solvers' cost in n, not a hand-arm model.

    Examples
    --------
    >>> chain_model(3).n, len(chain_model(4, dense=True).elements)
    (3, 7)
    """
    from harmonic.model import Element, Model, Point

    ids = [f"p{i}" for i in range(1, n + 1)]
    points = tuple(Point(p, p, 1.0 + i / max(n - 1, 1)) for i, p in enumerate(ids))
    elements = [Element(("ground", ids[0]), 2e4, 20.0)]
    elements += [Element((a, b), 2e4, 20.0) for a, b in zip(ids, ids[1:])]
    if dense:
        elements += [Element((ids[i], ids[j]), 1e3 / (j - i), 1.0) for i in range(n) for j in range(i + 2, n)]
    return Model(name=f"{'dense' if dense else 'chain'}-{n}", drive=ids[-1], points=points,
                 elements=tuple(elements), tool_mass=0.0)


def state_space(m, C, K, f):
    """``A, B, Cout, D`` of ``M z'' + C z' + K z = f u``: outputs the displacements, so ``H(iw) = Z``."""
    n = m.size
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K / m[:, None], -C / m[:, None]]])
    B = np.concatenate([np.zeros(n), f / m])[:, None]
    return A, B, np.hstack([np.eye(n), np.zeros((n, n))]), np.zeros((n, 1))


def baseline(systems, w, *, block: int | None = None) -> list[np.ndarray]:
    """Batched ``np.linalg.solve`` of the displacements alone (the stack ``D`` built and solved): list of (F, n).

    ``block``: that many frequencies per batch (bounded memory for large n); None: all at once.
    """
    out = []
    for _, m, C, K, f in systems:
        step = block or w.size
        parts = []
        for i in range(0, w.size, step):
            W = w[i:i + step, None, None]
            parts.append(np.linalg.solve(K - W**2 * np.diag(m) + 1j * W * C, f.astype(complex)))
        out.append(np.concatenate(parts))
    return out


def control_route(systems, w) -> list[np.ndarray]:
    """python-control's ``frequency_response`` of the state-space systems: list of (F, n)."""
    import control

    out = []
    for _, m, C, K, f in systems:
        resp = control.frequency_response(control.ss(*state_space(m, C, K, f)), w)
        data = resp.frdata if hasattr(resp, "frdata") else resp.fresp     # fresp: before 0.10.2
        out.append(np.asarray(data)[:, 0, :].T)
    return out


def scipy_tf(systems, w) -> list[np.ndarray]:
    """scipy.signal's transfer-function route: ``ss2tf`` then ``freqs`` per output: list of (F, n)."""
    from scipy import signal

    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # BadCoefficients: the very loss the accuracy table shows
        for _, m, C, K, f in systems:
            num, den = signal.ss2tf(*state_space(m, C, K, f))
            out.append(np.stack([signal.freqs(num[j], den, worN=w)[1] for j in range(m.size)], axis=1))
    return out


def solve_only(stacks, systems) -> list[np.ndarray]:
    """``np.linalg.solve`` alone on pre-built ``D`` stacks (the build is not timed)."""
    return [np.linalg.solve(D, f.astype(complex)) for D, (_, _, _, _, f) in zip(stacks, systems)]


def kernel(systems, w, threads: int | None = None) -> list[np.ndarray]:
    """The displacements by :func:`harmonic.engine.steady.displacement` (``threads``: ``HARMONIC_NUM_THREADS``)."""
    from harmonic.engine.steady import displacement

    with env("HARMONIC_NUM_THREADS", str(threads)) if threads else contextlib.nullcontext():
        return [displacement(m, C, K, w, f) for _, m, C, K, f in systems]
