"""Performance benchmark: harmonic's kernels against numpy, python-control, scipy and time stepping.

``python -m validation.benchmark`` (or ``harmonic bench``) times, in one run and
as the median of several repeats:

1. ``harmonic.sweep`` steady state, the five paper systems x 10^5 frequencies,
   everything in the Dataset (default engine: the compiled kernel of
   :mod:`harmonic.engine.compiled`; also with ``HARMONIC_ENGINE=numpy``, in a fresh
   process, and with an empty numba cache);
2. the baseline on the same work: batched ``np.linalg.solve`` for the
   displacements alone (the stack ``D = K - w^2 M + i w C`` built and solved);
3. python-control's ``frequency_response`` and scipy.signal's transfer-function
   route (``ss2tf`` + ``freqs``) on the same systems;
4. the window measure (``harmonic.engine.window.window_powers``) for the paper's 20
   cases (5 systems x 16/30/60/90 Hz, T = 300 s), and the time-domain module
   (``validation.simulate``) on one of them;
5. ``harmonic sweep --variants all`` end to end and ``import harmonic``, each in
   a fresh interpreter;

and measures the accuracy (maximum relative deviation from the batched
``np.linalg.solve`` reference, 0.1 Hz to 10 kHz, every catalog model) and the
peak memory of 10^6 frequencies x 5 variants (in child processes). It prints the
tables with the ratios to the baseline and the speed in points/s and writes them
to ``reports/performance.md`` (atomically; ``--out`` is checked before the timing
runs). ``--quick`` (a smoke run) writes nothing unless ``--out`` is given, so it
never overwrites the committed report. Everything from the heading
:data:`DESIGN_HEADING` on in an existing report is kept as it is (another
benchmark fills it in).

Examples
--------
>>> main(["--help"])  # doctest: +ELLIPSIS
usage: harmonic bench ...
0
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import ctypes
import datetime as _dt
import json
import os
import platform
import pstats
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["main", "Timing", "measure", "interleaved", "write_report", "machine", "first_touch", "DESIGN_HEADING",
           "PLACEHOLDER", "DEFAULT_OUT"]

ROOT = Path(__file__).resolve().parents[1]

#: The report's last section, owned by the design-studies benchmark: kept verbatim on rewrite.
DESIGN_HEADING = "## Design studies (dask)"

#: Written under :data:`DESIGN_HEADING` when the report has no such section yet.
PLACEHOLDER = "_Not measured yet: this section is filled in by the design-studies (dask) benchmark._\n"

PAPER_FREQUENCIES = (16.0, 30.0, 60.0, 90.0)
WINDOW = 300.0
F0 = 200.0


@dataclass
class Timing:
    """Wall-clock and CPU times [s] of the repeats of one benchmark item."""

    label: str
    work: str
    points: int
    wall: list = field(default_factory=list)
    cpu: list = field(default_factory=list)
    note: str = ""
    ref: "Timing | None" = None     # the baseline of this row's ratio (default: item 2)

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


def measure(label: str, work: str, points: int, fn, repeats: int, *, warmup: bool = True, note: str = "") -> Timing:
    """Time ``fn()`` ``repeats`` times (after one warm-up call unless ``warmup`` is False).

    Examples
    --------
    >>> t = measure("noop", "nothing", 1, lambda: None, 3)
    >>> len(t.wall), t.median >= 0
    (3, True)
    """
    if warmup:
        fn()
    t = Timing(label, work, points, note=note)
    for _ in range(max(int(repeats), 1)):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        t.wall.append(time.perf_counter() - w0)
        t.cpu.append(time.process_time() - c0)
    return t


def release_memory() -> None:
    """Give the freed heap memory back to the OS (glibc ``malloc_trim``; elsewhere a no-op).

    Before a call, this makes every array the call allocates fresh memory that
    page-faults on first write (the "cold" rows of the report), instead of
    memory that an earlier call freed and the allocator kept.

    Examples
    --------
    >>> release_memory()
    """
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass


def interleaved(timings: list[Timing], fns: list, repeats: int, *, cold: bool = False) -> list[Timing]:
    """Time several items round-robin (one warm-up each), so that every item sees the same machine state.

    ``cold``: :func:`release_memory` before every timed call.

    Examples
    --------
    >>> a, b = interleaved([Timing("a", "", 1), Timing("b", "", 1)], [lambda: None, lambda: None], 2)
    >>> len(a.wall), len(b.wall)
    (2, 2)
    """
    for fn in fns:
        fn()
    for _ in range(max(int(repeats), 1)):
        for t, fn in zip(timings, fns):
            if cold:
                release_memory()
            c0, w0 = time.process_time(), time.perf_counter()
            fn()
            t.wall.append(time.perf_counter() - w0)
            t.cpu.append(time.process_time() - c0)
    return timings


# ----------------------------------------------------------------------------- systems


def _systems(names=None):
    """``(name, m, C, K, f)`` of the paper's five systems (or ``names``), the tool mass on the drive point."""
    from harmonic.catalog import PAPER, load
    from harmonic.sweep import model_arrays

    out = []
    for name in names or PAPER:
        model = load(name)
        m, C, K = model_arrays(model)
        f = np.zeros(model.n)
        f[model.drive_index] = F0
        out.append((name, m, C, K, f))
    return out


def _state_space(m, C, K, f):
    """``A, B, Cout, D`` of ``M z'' + C z' + K z = f u``: outputs the displacements, so ``H(iw) = Z``."""
    n = m.size
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K / m[:, None], -C / m[:, None]]])
    B = np.concatenate([np.zeros(n), f / m])[:, None]
    return A, B, np.hstack([np.eye(n), np.zeros((n, n))]), np.zeros((n, 1))


def _baseline(systems, w):
    """Batched np.linalg.solve of the displacements alone: list of (F, n)."""
    out = []
    for _, m, C, K, f in systems:
        W = w[:, None, None]
        out.append(np.linalg.solve(K - W**2 * np.diag(m) + 1j * W * C, f.astype(complex)))
    return out


def _control(systems, w):
    import control

    out = []
    for _, m, C, K, f in systems:
        resp = control.frequency_response(control.ss(*_state_space(m, C, K, f)), w)
        data = resp.frdata if hasattr(resp, "frdata") else resp.fresp     # fresp: before 0.10.2
        out.append(np.asarray(data)[:, 0, :].T)
    return out


def _scipy_tf(systems, w):
    """scipy.signal's transfer-function route: ``ss2tf`` then ``freqs`` per output."""
    from scipy import signal

    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # BadCoefficients: the very loss this item shows
        for _, m, C, K, f in systems:
            num, den = signal.ss2tf(*_state_space(m, C, K, f))
            out.append(np.stack([signal.freqs(num[j], den, worN=w)[1] for j in range(m.size)], axis=1))
    return out


def _solve_only(stacks, systems):
    """``np.linalg.solve`` alone on pre-built ``D`` stacks (the build is not timed)."""
    return [np.linalg.solve(D, f.astype(complex)) for D, (_, _, _, _, f) in zip(stacks, systems)]


@contextlib.contextmanager
def _env(name: str, value: str):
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


def _numpy_sweep(freq):
    import harmonic

    with _env("HARMONIC_ENGINE", "numpy"):
        return harmonic.sweep("all", freq)


def _one_thread_sweep(freq):
    import harmonic

    with _env("HARMONIC_NUM_THREADS", "1"):
        return harmonic.sweep("all", freq)


def _unfaulted_sweep(freq):
    """``harmonic.sweep`` with :func:`harmonic.pages.prefault` switched off (the kernel faults its pages in)."""
    import importlib

    module = importlib.import_module("harmonic.sweep")
    saved = module.prefault
    module.prefault = lambda arrays, **kw: 0
    try:
        return module.sweep("all", freq)
    finally:
        module.prefault = saved


def _fresh_process(nfreq: int, repeats: int, engine: str) -> tuple[Timing, Timing]:
    """``harmonic.sweep`` of 5 x ``nfreq`` in a fresh interpreter: with the numba cache, and with an empty one."""
    code = f"import numpy as np, harmonic; harmonic.sweep('all', np.linspace(0.1, 1000.0, {nfreq}))"
    work = f"5 systems x {nfreq:,} frequencies"
    _run([sys.executable, "-c", code], check=True)                 # fills the on-disk cache if it is empty
    cached = measure("`harmonic.sweep` in a fresh process (subprocess)", work, 1,
                     lambda: _run([sys.executable, "-c", code], check=True), repeats, warmup=False,
                     note=f"interpreter, imports, the sweep ({engine}; numba's import and the cached kernel's load "
                          "included if it is the compiled kernel)")

    def compile_once():
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=_subprocess_env() | {"NUMBA_CACHE_DIR": tmp},
                           capture_output=True, text=True, timeout=900, check=True)

    compiled = measure("the same with an empty numba cache (subprocess)", work, 1, compile_once,
                       min(repeats, 3), warmup=False, note="the first run after an install: the kernel is compiled")
    return cached, compiled


def _kernel(systems, w, threads: int | None = None):
    from harmonic.engine.steady import displacement

    if threads is None:
        return [displacement(m, C, K, w, f) for _, m, C, K, f in systems]
    from harmonic.engine.elimination import solve_symmetric

    return [solve_symmetric(m, C, K, w, f, threads=threads) for _, m, C, K, f in systems]


def _refined(m, C, K, w, f, Z):
    """One step of iterative refinement with the residual in extended precision (np.longdouble)."""
    from harmonic.engine.steady import dynamic_stiffness

    L = np.longdouble
    wl = w.astype(L)[:, None, None]
    D = K.astype(L) - wl**2 * np.diag(m).astype(L) + 1j * wl * C.astype(L)
    r = f.astype(L) - np.einsum("fij,fj->fi", D, Z.astype(np.clongdouble))
    return Z + np.linalg.solve(dynamic_stiffness(m, C, K, w), r.astype(complex)[..., None])[..., 0]


# ----------------------------------------------------------------------------- items


def _profile(fn, top: int = 10, runs: int = 3) -> list[tuple[str, int, float]]:
    """(function, calls, own time [ms]) per call of ``fn``: the ``top`` entries, profiled over ``runs`` calls."""
    fn()
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(runs):
        fn()
    prof.disable()
    stats = pstats.Stats(prof).stats
    rows = []
    for (file, line, name), (_, calls, tottime, _, _) in stats.items():
        where = f"{Path(file).name}:{line}({name})" if line else name
        rows.append((where, calls // runs, 1e3 * tottime / runs))
    return sorted(rows, key=lambda r: -r[2])[:top]


def _window_args():
    return [(m, C, K, 2 * np.pi * np.array(PAPER_FREQUENCIES), f) for _, m, C, K, f in _systems()]


def _window_cases(args):
    from harmonic.engine.window import window_powers

    return [window_powers(*a, WINDOW) for a in args]


def _time_domain() -> Timing:
    """``validation.simulate`` on one paper case (or scipy's DOP853 by hand if it is missing)."""
    case, freq = "dong2007-v1", 90.0
    work = f"{case} at {freq:g} Hz, {WINDOW:g} s from rest"
    try:
        from validation.simulate import simulate
    except ImportError as exc:                       # pragma: no cover - depends on the other module
        return _solve_ivp_by_hand(case, freq, work, f"validation.simulate unavailable ({exc}); ")
    t = measure("time domain: `validation.simulate` (settings='paper')", work, 1,
                lambda: simulate(case, freq, WINDOW, settings="paper"), 1, warmup=False)
    t.note = "the paper's protocol (LSODA, rtol 1e-3); one run, no repeats"
    return t


def _solve_ivp_by_hand(case, freq, work, why):        # pragma: no cover - fallback only
    from scipy.integrate import solve_ivp

    (_, m, C, K, f), = _systems([case])
    A, B, _, _ = _state_space(m, C, K, f)
    w = 2 * np.pi * freq
    t = measure("time domain: scipy solve_ivp DOP853 (by hand)", work, 1,
                lambda: solve_ivp(lambda t, x: A @ x + B[:, 0] * np.sin(w * t), (0.0, WINDOW), np.zeros(A.shape[0]),
                                  method="DOP853", rtol=1e-10, atol=1e-12), 1, warmup=False)
    t.note = why + "state only, no power quadratures; one run"
    return t


def _subprocess_env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _run(args, **kw):
    return subprocess.run(args, cwd=ROOT, env=_subprocess_env(), capture_output=True, text=True, timeout=900, **kw)


def _cli(repeats: int) -> Timing:
    work = "5 systems x 1000 frequencies, NetCDF written"
    if not (ROOT / "harmonic" / "cli.py").exists():
        return Timing("`harmonic sweep --variants all` (subprocess)", work, 5000, note="skipped: harmonic/cli.py missing")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "sweep.nc"
        cmd = [sys.executable, "-m", "harmonic.cli", "sweep", "--variants", "all", "--out", str(out)]
        done = _run(cmd)
        if done.returncode != 0:
            return Timing("`harmonic sweep --variants all` (subprocess)", work, 5000,
                          note=f"skipped: exit {done.returncode}: {done.stderr.strip().splitlines()[-1:]}")
        return measure("`harmonic sweep --variants all` (subprocess)", work, 5000, lambda: _run(cmd, check=True),
                       repeats, warmup=False, note="process start, imports, sweep and NetCDF write")


_HEAVY = ("matplotlib", "scipy.integrate", "dask", "distributed", "numba")


def _import(repeats: int) -> tuple[Timing, Timing, list[str]]:
    probe = ("import json, sys, harmonic; print(json.dumps(sorted(m for m in sys.modules "
             f"if any(m == h or m.startswith(h + '.') for h in {_HEAVY!r}))))")
    heavy = json.loads(_run([sys.executable, "-c", probe], check=True).stdout.strip().splitlines()[-1])
    bare = measure("`python -c pass` (interpreter start)", "fresh interpreter", 1,
                   lambda: _run([sys.executable, "-c", "pass"], check=True), repeats, warmup=False)
    imp = measure("`import harmonic` (subprocess)", "fresh interpreter", 1,
                  lambda: _run([sys.executable, "-c", "import harmonic"], check=True), repeats, warmup=False)
    return imp, bare, heavy


def _peak_rss() -> int:
    """This process's resident-set high-water mark [bytes]: ``VmHWM`` (Linux), else ``ru_maxrss``.

    ``ru_maxrss`` of a child started by ``subprocess`` keeps its parent's mark (Linux carries
    it over fork and exec); ``VmHWM`` belongs to the child's own address space.

    Examples
    --------
    >>> _peak_rss() > 0
    True
    """
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    scale = 1 if sys.platform == "darwin" else 1024          # bytes on macOS, kB elsewhere
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale


def _memory_child(what: str, npoints: int) -> None:
    """Run in a child process: peak memory of ``what`` ("kernel" or "sweep") for 5 systems x ``npoints``; JSON out."""
    import tracemalloc

    import harmonic
    from harmonic.engine import compiled
    from harmonic.engine.steady import steady_response

    freq = np.linspace(0.1, 1000.0, npoints)
    systems = _systems()
    if compiled.use_compiled(npoints):         # imports (numba, the cached kernel, xarray's lazy modules) are
        with _env("HARMONIC_ENGINE", "numba"):  # not the sweep's memory: done before tracing ("RSS before")
            harmonic.sweep("all", freq[:1000])
            steady_response(*systems[0][1:4], 2 * np.pi * freq[:1000], systems[0][4])
    base = _peak_rss()
    tracemalloc.start()
    if what == "kernel":
        kept = [steady_response(m, C, K, 2 * np.pi * freq, f) for _, m, C, K, f in systems]
    else:
        kept = harmonic.sweep("all", freq)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(json.dumps({"what": what, "points": npoints, "traced_peak": peak, "traced_kept": current,
                      "maxrss": _peak_rss(), "rss_before": base,
                      "kept_type": type(kept).__name__}))


def _memory(npoints: int) -> list[dict]:
    rows = []
    for what in ("kernel", "sweep"):
        code = f"from validation.benchmark import _memory_child; _memory_child({what!r}, {npoints})"
        done = _run([sys.executable, "-c", code])
        if done.returncode == 0:
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
        else:
            rows.append({"what": what, "points": npoints, "error": done.stderr.strip().splitlines()[-1:]})
    return rows


def _accuracy(npoints: int) -> list[dict]:
    """Max relative deviations from the np.linalg.solve reference, 0.1 Hz-10 kHz, every catalog model."""
    from harmonic.catalog import names

    freq = np.geomspace(0.1, 1e4, npoints)
    w = 2 * np.pi * freq
    rows = []
    for sysm in _systems(names()):
        name, m, C, K, f = sysm
        ref = _baseline([sysm], w)[0]
        fine = _refined(m, C, K, w, f, ref)

        def dev(Z, R=ref, mask=slice(None)):
            return float(np.max(np.abs(Z[mask] - R[mask]) / np.abs(R[mask])))

        fast = _kernel([sysm], w)[0]
        from harmonic.engine.steady import steady_response

        with _env("HARMONIC_ENGINE", "numba"):
            comp = steady_response(m, C, K, w, f)[0]
        ctl = _control([sysm], w)[0]
        tf = _scipy_tf([sysm], w)[0]
        rows.append({"model": name, "compiled": dev(comp), "compiled_refined": dev(comp, fine),
                     "harmonic": dev(fast), "harmonic_refined": dev(fast, fine),
                     "lapack_refined": dev(ref, fine), "control": dev(ctl),
                     "scipy_100": dev(tf, mask=freq <= 100), "scipy_1k": dev(tf, mask=freq <= 1e3), "scipy_10k": dev(tf)})
    return rows


# ----------------------------------------------------------------------------- machine


def first_touch(nbytes: int = 64 * 2**20, repeats: int = 5) -> tuple[float, float, float]:
    """Write bandwidth [GB/s] into fresh (page-faulting) memory, into memory already mapped, and the rate of
    :func:`harmonic.pages.prefault` (mapping and zeroing fresh pages, no writes; NaN where unsupported); medians.

    Every array a sweep returns is fresh memory: on this kind of machine (a VM,
    transparent hugepages on ``madvise``) faulting the pages in costs about as much
    as computing the values, so this bounds what any Dataset-producing code can reach.

    Examples
    --------
    >>> fresh, mapped, prefault = first_touch(2**20, 1)
    >>> fresh > 0 and mapped > 0
    True
    """
    from harmonic.pages import prefault, supported

    fresh, warm, zeroed = [], [], []
    for _ in range(repeats):
        release_memory()
        t0 = time.perf_counter()
        a = np.empty(nbytes // 8)
        a.fill(1.0)
        t1 = time.perf_counter()
        a.fill(2.0)
        t2 = time.perf_counter()
        fresh.append(nbytes / (t1 - t0) / 1e9)
        warm.append(nbytes / (t2 - t1) / 1e9)
        del a
        release_memory()
        a = np.empty(nbytes // 8)
        t0 = time.perf_counter()
        done = prefault([a], min_bytes=0)
        zeroed.append(done / (time.perf_counter() - t0) / 1e9 if supported() else float("nan"))
        del a
    return statistics.median(fresh), statistics.median(warm), statistics.median(zeroed)


def machine() -> dict:
    """CPU, cores, memory, load, versions, BLAS and the environment variables that steer it.

    Examples
    --------
    >>> info = machine()
    >>> sorted(k for k in ("cpu", "cores", "versions", "blas", "env") if k in info)
    ['blas', 'cores', 'cpu', 'env', 'versions']
    """
    info = {"python": platform.python_version(), "platform": platform.platform()}
    try:
        text = Path("/proc/cpuinfo").read_text()
        info["cpu"] = next((ln.split(":", 1)[1].strip() for ln in text.splitlines() if ln.startswith("model name")), "?")
        flags = next((ln.split(":", 1)[1].split() for ln in text.splitlines() if ln.startswith("flags")), [])
        info["simd"] = " ".join(x for x in ("avx2", "fma", "avx512f") if x in flags)
    except OSError:
        info["cpu"] = platform.processor() or "?"
    info["cores"] = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        kb = next(int(ln.split()[1]) for ln in Path("/proc/meminfo").read_text().splitlines()
                  if ln.startswith("MemTotal"))
        info["memory"] = f"{kb / 2**20:.1f} GiB"
    except (OSError, StopIteration):
        pass
    try:
        info["transparent_hugepage"] = Path("/sys/kernel/mm/transparent_hugepage/enabled").read_text().strip()
    except OSError:
        pass
    import scipy
    import xarray

    import harmonic

    info["versions"] = {"harmonic": harmonic.__version__, "numpy": np.__version__, "scipy": scipy.__version__,
                        "xarray": xarray.__version__}
    try:
        import numba

        info["versions"]["numba"] = numba.__version__
    except ImportError:
        pass
    try:
        import control

        info["versions"]["control (python-control)"] = control.__version__
    except ImportError:
        pass
    try:
        from threadpoolctl import threadpool_info

        info["blas"] = "; ".join(f"{d.get('internal_api')} {d.get('version')} ({d.get('num_threads')} threads, "
                                 f"{d.get('architecture')})" for d in threadpool_info())
    except ImportError:
        try:
            cfg = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
            info["blas"] = f"{cfg.get('name')} {cfg.get('version')} (numpy build config; threadpoolctl not installed)"
        except Exception:                             # pragma: no cover - depends on the numpy build
            info["blas"] = "?"
    keys = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
            "HARMONIC_NUM_THREADS")
    info["env"] = {k: os.environ[k] for k in keys if k in os.environ}
    info["first_touch"] = first_touch()
    return info


# ----------------------------------------------------------------------------- report


def _ms(s: float) -> str:
    return "-" if s != s else f"{1e3 * s:,.1f}"


def _rate(r: float) -> str:
    return "-" if r != r else f"{r:,.3g}"


def _by(res: dict, key: str) -> float:
    """Median wall time [s] of item ``key`` of the results (NaN if it was not timed)."""
    return next((t.median for k, t in res["timings"] if k == key), float("nan"))


def render(res: dict) -> str:
    """The report's Markdown (everything before :data:`DESIGN_HEADING`) from :func:`main`'s results dict."""
    mach, base = res["machine"], res["baseline"].median
    lines = [
        "# Performance",
        "",
        f"Written by `python -m validation.benchmark` ({'quick' if res['quick'] else 'full'} run, "
        f"{res['date']}); each time is the median of {res['repeats']} repeats after a warm-up, in one run; items 1, "
        "1a, 1e, 1b, 2, 2a, 2b, 2c and 3b are timed round-robin so that they see the same machine state "
        "(python-control: fewer repeats, see the table). Items 1-cold, 1a-cold, 1e-cold and 2-cold repeat 1, 1a, 1e "
        "and 2 "
        "round-robin with "
        "the freed heap memory given back to the OS (`malloc_trim`) before every call, so that every array they "
        "allocate page-faults on first write; their ratio is to 2-cold. Wall-clock times; the CPU column is this "
        "process's CPU time (summed over its threads), which is less sensitive to other load on the machine. Re-run: "
        "`python -m validation.benchmark` (`--quick` for a smoke run).",
        "",
        "## Machine",
        "",
        "| | |",
        "|---|---|",
        f"| CPU | {mach.get('cpu')} ({mach.get('cores')} usable cores; {mach.get('simd', '')}) |",
        f"| memory | {mach.get('memory', '?')}; transparent hugepages: {mach.get('transparent_hugepage', '?')} |",
        f"| write bandwidth (64 MB) | {mach['first_touch'][0]:.1f} GB/s into fresh memory (page faults), "
        f"{mach['first_touch'][1]:.1f} GB/s into mapped memory; `harmonic.pages.prefault` maps fresh pages at "
        f"{mach['first_touch'][2]:.1f} GB/s |",
        f"| load average (1 min) | {res['load'][0]:.2f} at start, {res['load'][1]:.2f} at end |",
        f"| Python | {mach['python']} ({mach['platform']}) |",
        "| versions | " + ", ".join(f"{k} {v}" for k, v in mach["versions"].items()) + " |",
        f"| BLAS | {mach.get('blas')} |",
        "| environment | " + (", ".join(f"`{k}={v}`" for k, v in mach["env"].items()) or "none of the BLAS/threads "
                             "variables set") + " |",
        "",
        "## Speed",
        "",
        f"Ratio = baseline time / item time (> 1: faster than the baseline). Baseline: item 2. "
        f"{res['nfreq']:,} frequencies per system, linearly spaced 0.1 Hz-1 kHz.",
        "",
        "| # | item | work | median wall [ms] | min wall [ms] | median CPU [ms] | points/s | "
        "ratio to baseline (wall) | ratio (CPU) | note |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    base_cpu = res["baseline"].cpu_median
    for key, t in res["timings"]:
        same = t.wall and key[0] in "123" and "process" not in t.label and "numba cache" not in t.label
        ref = t.ref or res["baseline"]
        ratio = f"{ref.median / t.median:.2f}x" if same else "-"
        rcpu = f"{ref.cpu_median / t.cpu_median:.2f}x" if same and t.cpu_median > 0 and key != "2b" else "-"
        lines.append(f"| {key} | {t.label} | {t.work} | {_ms(t.median)} | {_ms(min(t.wall, default=float('nan')))} | "
                     f"{_ms(t.cpu_median)} | "
                     f"{_rate(t.rate) if t.points > 1 else '-'} | {ratio} | {rcpu} | {t.note} |")
    sweep, window = res["sweep"], res["window"]
    ratio = base / sweep.median
    cold = res["cold"]
    cold_ratio = cold[1].median / cold[0].median
    lines += [
        "",
        "### Targets",
        "",
        f"- `harmonic.sweep` steady (everything in the Dataset) vs the displacements alone by `np.linalg.solve`: "
        f"**{ratio:.2f}x** wall, {base_cpu / sweep.cpu_median:.2f}x CPU (target >= 8x: "
        f"{'met' if ratio >= 8 else 'not met'}); the displacement kernel alone: "
        f"**{base / res['kernel'].median:.2f}x** wall, {base_cpu / res['kernel'].cpu_median:.2f}x CPU (numpy kernel, "
        f"item 2a); against `np.linalg.solve` alone on pre-built stacks (item 2c): "
        f"**{res['solve_only'].median / sweep.median:.2f}x**.",
        f"- Against the other libraries on the same work: **{_by(res, '3a') / sweep.median:,.0f}x** faster than "
        f"python-control (item 3a), **{_by(res, '3b') / sweep.median:.1f}x** faster than scipy's transfer-function "
        "route (item 3b, which also loses accuracy towards 1 kHz, see Accuracy).",
        f"- One thread (item 1a): **{base / res['one_thread'].median:.2f}x**; without the prefault (item 1e): "
        f"**{base / res['unfaulted'].median:.2f}x**. Cold memory (every array fresh, items 1-cold / 2-cold): "
        f"**{cold_ratio:.2f}x** ({_ms(cold[0].median)} ms vs {_ms(cold[1].median)} ms, slowest of "
        f"{len(cold[0].wall)} calls {_ms(max(cold[0].wall))} ms); one thread, cold: "
        f"**{cold[1].median / cold[2].median:.2f}x**; no prefault, cold: **{cold[1].median / cold[3].median:.2f}x** "
        f"(slowest call {_ms(max(cold[3].wall))} ms).",
        f"- Bound: the Dataset holds {res['dataset_mb']:,.0f} MB; writing that into new memory at the measured "
        f"{mach['first_touch'][0]:.1f} GB/s takes {res['dataset_mb'] / mach['first_touch'][0]:,.0f} ms by itself, "
        f"into mapped memory at {mach['first_touch'][1]:.1f} GB/s {res['dataset_mb'] / mach['first_touch'][1]:,.0f} ms; "
        f"mapping it first (the prefault, one thread) at {mach['first_touch'][2]:.1f} GB/s "
        f"{res['dataset_mb'] / mach['first_touch'][2]:,.0f} ms; against an 8x budget of {_ms(base / 8)} ms for "
        "everything.",
        f"- Window measure, 20 paper cases: **{_ms(window.median)} ms** (target < 20 ms: "
        f"{'met' if window.median < 0.02 else 'not met'}).",
        f"- `import harmonic` in a fresh interpreter loads: {', '.join(res['heavy']) or 'none'} of "
        f"{', '.join(_HEAVY)} (also asserted by `tests/test_import.py`).",
        "",
        "### Where `harmonic.sweep` spends its time (profile right after item 1, per call, mean of 3)",
        "",
        "| function | calls | own time [ms] |",
        "|---|---:|---:|",
        *(f"| `{name}` | {calls} | {ms:.1f} |" for name, calls, ms in res["sweep_profile"]),
        "",
        "### Where the window measure spends its time (profile of the 20 cases, mean of 3 runs)",
        "",
        "| function | calls | own time [ms] |",
        "|---|---:|---:|",
        *(f"| `{name}` | {calls} | {ms:.1f} |" for name, calls, ms in res["window_profile"]),
        "",
        "## Accuracy",
        "",
        f"Maximum relative deviation `|Z - Z_ref| / |Z_ref|` over the points and {res['nacc']:,} log-spaced "
        "frequencies from 0.1 Hz to 10 kHz; `Z_ref` is the batched `np.linalg.solve` reference. "
        "'refined' is the reference after one step of iterative refinement with the residual in extended precision "
        "(`np.longdouble`), to show which of the two double-precision solvers is closer to the exact answer.",
        "",
        "| model | compiled kernel vs ref | compiled vs refined | numpy kernel vs ref | numpy kernel vs refined | "
        "np.linalg.solve vs refined | python-control vs ref | scipy TF vs ref (<= 100 Hz) | (<= 1 kHz) | (<= 10 kHz) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        *(f"| {r['model']} | {r['compiled']:.1e} | {r['compiled_refined']:.1e} | "
          f"{r['harmonic']:.1e} | {r['harmonic_refined']:.1e} | {r['lapack_refined']:.1e} | "
          f"{r['control']:.1e} | {r['scipy_100']:.1e} | {r['scipy_1k']:.1e} | {r['scipy_10k']:.1e} |"
          for r in res["accuracy"]),
        "",
        "## Memory",
        "",
        f"Peak memory for 5 variants x {res['nmem']:,} frequencies, each in a fresh child process: `traced` is "
        "tracemalloc's peak of the Python/numpy allocations, `kept` what the result holds at the end, "
        "`max RSS` the process high-water mark (including the interpreter and imports, `RSS before` the mark "
        "after the imports).",
        "",
        "| what | traced peak [MB] | kept [MB] | peak - kept (working memory) [MB] | max RSS [MB] | RSS before [MB] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    labels = {"kernel": "`steady_response` per system (displacement + 3 powers), results kept",
              "sweep": "`harmonic.sweep('all', ...)` Dataset"}
    for row in res["memory"]:
        if "error" in row:
            lines.append(f"| {labels[row['what']]} | failed: {row['error']} | | | | |")
            continue
        mb = {k: row[k] / 1e6 for k in ("traced_peak", "traced_kept", "maxrss", "rss_before")}
        lines.append(f"| {labels[row['what']]} | {mb['traced_peak']:,.0f} | {mb['traced_kept']:,.0f} | "
                     f"{mb['traced_peak'] - mb['traced_kept']:,.0f} | {mb['maxrss']:,.0f} | {mb['rss_before']:,.0f} |")
    lines.append("")
    return "\n".join(lines) + "\n"


def write_report(text: str, path: str | os.PathLike) -> Path:
    """Write ``text`` to ``path`` atomically, keeping the section from :data:`DESIGN_HEADING` on if the file has one.

    The text goes to a temporary file in the same directory, which replaces
    ``path`` only when complete (:func:`os.replace`); on an error nothing changes.

    Without such a section, the heading and :data:`PLACEHOLDER` are appended, so
    the design-studies benchmark can replace (or append to) everything after the
    heading.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "performance.md"
    >>> _ = p.write_text("# old\\n\\n" + DESIGN_HEADING + "\\n\\nkept table\\n")
    >>> _ = write_report("# Performance\\n\\nnew\\n", p)
    >>> p.read_text().endswith(DESIGN_HEADING + "\\n\\nkept table\\n"), "old" in p.read_text()
    (True, False)
    """
    path = Path(path)
    tail = f"{DESIGN_HEADING}\n\n{PLACEHOLDER}"
    if path.exists():
        old = path.read_text()
        at = 0 if old.startswith(DESIGN_HEADING) else old.find("\n" + DESIGN_HEADING) + 1
        if at > 0 or old.startswith(DESIGN_HEADING):
            tail = old[at:]
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text.rstrip("\n") + "\n\n" + tail)
        from harmonic.io import publish

        publish(tmp, path)           # atomic: the old report stays whole until the new one is complete
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


# ----------------------------------------------------------------------------- main


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr, ``harmonic: error: ...``, exit status 2."""

    def error(self, message):  # noqa: D102 (argparse API)
        print(f"harmonic: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


#: The committed report, written by a full run without ``--out``.
DEFAULT_OUT = ROOT / "reports" / "performance.md"


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="harmonic bench",
        description="Time harmonic's steady sweep, the np.linalg.solve baseline, python-control, scipy.signal, the "
                    "window measure, the time-domain module, the CLI and the import; measure accuracy and memory; "
                    "write reports/performance.md (a --quick run writes nothing unless --out is given).",
        epilog="examples:\n  harmonic bench\n  harmonic bench --quick                   # prints the tables, "
               "writes nothing\n  harmonic bench --quick --out /tmp/perf.md\n"
               "  python -m validation.benchmark --repeats 9",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=7, help="repeats per item; the median is reported (default: 7)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="report file; its design-studies section is kept (default: reports/performance.md, "
                        "or nothing with --quick)")
    p.add_argument("--quick", action="store_true",
                   help="smoke run: 10^4 frequencies, at most 3 repeats, 10^5 frequencies for memory; prints the "
                        "tables and writes no report unless --out is given")
    return p


def _target(args) -> str | Path | None:
    """The report file of the parsed arguments: ``--out``, else None for ``--quick``, else :data:`DEFAULT_OUT`.

    Examples
    --------
    >>> _target(_parser().parse_args(["--quick"])) is None, _target(_parser().parse_args([])) == DEFAULT_OUT
    (True, True)
    """
    if args.out is not None:
        return args.out
    return None if args.quick else DEFAULT_OUT


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the tables and write the report; returns the exit status.

    Exit status 2 with one line ``harmonic: error: ...`` on stderr for bad arguments
    or an unwritable ``--out`` (checked before the timing runs).
    """
    from harmonic import HarmonicError

    from .cli import check_writable

    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:                        # --help, or a usage error (exit 2)
        return int(exc.code or 0)
    if args.repeats < 1:
        print("harmonic: error: --repeats must be >= 1, got " + str(args.repeats), file=sys.stderr)
        return 2
    out = _target(args)
    if out is not None:
        try:
            out = check_writable(out, directory=False)
        except HarmonicError as e:
            print(f"harmonic: error: {e}", file=sys.stderr)
            return 2
    import harmonic

    quick = args.quick
    repeats = min(args.repeats, 3) if quick else args.repeats
    nfreq, nmem, nacc = (10**4, 10**5, 2001) if quick else (10**5, 10**6, 20001)
    load0 = os.getloadavg()[0]
    freq = np.linspace(0.1, 1000.0, nfreq)
    w = 2 * np.pi * freq
    systems = _systems()
    pts = len(systems) * nfreq
    work = f"5 systems x {nfreq:,} frequencies"
    log = print
    log(f"harmonic bench: {work}, {repeats} repeats", flush=True)
    timings = []

    def add(key, t):
        timings.append((key, t))
        log(f"  {key:>3} {t.label}: {_ms(t.median)} ms", flush=True)
        return t

    import scipy

    from harmonic.engine import compiled
    from harmonic.engine.steady import dynamic_stiffness

    nt = compiled.threads() if compiled.use_compiled(nfreq) else 1
    engine = (f"compiled kernel (numba), {nt} thread{'s' if nt > 1 else ''}" if compiled.use_compiled(nfreq)
              else "numpy kernel")
    stacks = [dynamic_stiffness(m, C, K, w) for _, m, C, K, f in systems]
    items = interleaved([
        Timing("`harmonic.sweep` steady, everything in the Dataset", work, pts, note=f"default engine: {engine}"),
        Timing("`harmonic.sweep` steady with `HARMONIC_NUM_THREADS=1`", work, pts, note="one thread"),
        Timing("`harmonic.sweep` steady without the prefault", work, pts,
               note="default threads; fresh pages faulted in by the kernel threads"),
        Timing("`harmonic.sweep` steady with `HARMONIC_ENGINE=numpy`", work, pts, note="the numpy kernel"),
        Timing("baseline: batched `np.linalg.solve`, displacements alone", work, pts, note="D stack built and solved"),
        Timing("`harmonic.engine.steady.displacement` (numpy kernel), displacements alone", work, pts),
        Timing("the numpy kernel with 2 threads (`HARMONIC_NUM_THREADS=2`)", work, pts,
               note="opt-in; default is 1 thread"),
        Timing("`np.linalg.solve` alone on pre-built D stacks", work, pts, note="the stack build not timed"),
        Timing(f"scipy {scipy.__version__} `signal.ss2tf` + `signal.freqs` (TF route)", work, pts,
               note="loses accuracy towards 1 kHz, see Accuracy"),
    ], [lambda: harmonic.sweep("all", freq), lambda: _one_thread_sweep(freq), lambda: _unfaulted_sweep(freq),
        lambda: _numpy_sweep(freq),
        lambda: _baseline(systems, w),
        lambda: _kernel(systems, w), lambda: _kernel(systems, w, threads=2), lambda: _solve_only(stacks, systems),
        lambda: _scipy_tf(systems, w)], repeats)
    sweep, _, _, _, baseline, kernel, _, solve_only, _ = [
        add(k, t) for k, t in zip(("1", "1a", "1e", "1b", "2", "2a", "2b", "2c", "3b"), items)]
    del stacks
    cold = interleaved([
        Timing("item 1, cold memory", work, pts, note="`malloc_trim` before each call"),
        Timing("item 1a (one thread), cold memory", work, pts, note="`malloc_trim` before each call"),
        Timing("item 1e (no prefault), cold memory", work, pts, note="`malloc_trim` before each call"),
        Timing("item 2, cold memory", work, pts, note="`malloc_trim` before each call"),
    ], [lambda: harmonic.sweep("all", freq), lambda: _one_thread_sweep(freq), lambda: _unfaulted_sweep(freq),
        lambda: _baseline(systems, w)], repeats, cold=True)
    for t in cold:
        t.ref = cold[-1]
    cold = [cold[0], cold[3], cold[1], cold[2]]      # (item 1, item 2, item 1a, item 1e) for the targets
    add("1-cold", cold[0])
    add("1a-cold", cold[2])
    add("1e-cold", cold[3])
    add("2-cold", cold[1])
    fresh, empty_cache = _fresh_process(nfreq, min(repeats, 5), engine)
    add("1c", fresh)
    add("1d", empty_cache)
    sweep_profile = _profile(lambda: harmonic.sweep("all", freq))
    import control

    add("3a", measure(f"python-control {control.__version__} `frequency_response`", work, pts,
                      lambda: _control(systems, w), min(repeats, 3), warmup=False,
                      note=f"{min(repeats, 3)} repeats, no warm-up (a Python loop over frequencies)"))
    timings.sort(key=lambda kt: kt[0])
    wargs = _window_args()
    window = add("4a", measure("`harmonic.engine.window.window_powers`, the paper's 20 cases (T = 300 s)",
                               "5 systems x 16/30/60/90 Hz", 20, lambda: _window_cases(wargs), max(repeats, 9)))
    add("4b", measure("`harmonic.sweep(..., window=300)`, the 20 cases, whole Dataset", "5 systems x 4 frequencies",
                      20, lambda: harmonic.sweep("all", PAPER_FREQUENCIES, window=WINDOW), max(repeats, 9)))
    add("4c", _time_domain())
    add("5a", _cli(min(repeats, 5)))
    imp, bare, heavy = _import(min(repeats, 5))
    add("5b", imp)
    add("5c", bare)
    log("  profiling, memory and accuracy ...", flush=True)
    res = {
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "quick": quick,
        "repeats": repeats, "nfreq": nfreq, "nmem": nmem, "nacc": nacc, "timings": timings, "sweep": sweep,
        "baseline": baseline, "kernel": kernel, "window": window, "heavy": heavy, "cold": cold,
        "solve_only": solve_only, "one_thread": dict(timings)["1a"], "unfaulted": dict(timings)["1e"],
        "sweep_profile": sweep_profile,
        "dataset_mb": harmonic.sweep("all", freq).nbytes / 1e6,
        "window_profile": _profile(lambda: _window_cases(wargs)),
        "memory": _memory(nmem), "accuracy": _accuracy(nacc), "machine": machine(),
    }
    res["load"] = (load0, os.getloadavg()[0])
    text = render(res)
    print(text)
    if out is None:
        print("harmonic bench: quick run, no report written (give --out FILE to write one)")
        return 0
    path = write_report(text, out)
    print(f"harmonic bench: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
