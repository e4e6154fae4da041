"""Performance benchmark (``harmonic bench``): runs the benchmark sections and assembles ``reports/performance.md``.

Each section is a module ``validation/bench/*.py`` that measures one thing and
has the same interface: ``run(*, quick: bool) -> dict`` (the measurements;
progress lines on stdout) and ``render(result: dict) -> str`` (a Markdown
section, ``## Title`` first). :data:`SECTIONS` lists them in report order; a
new section plugs in by one line there. Every figure is a ratio to a baseline
timed in the same run, each time the median of repeats; the machine (CPU,
cores, BLAS, versions, write bandwidth) and its load at the start and the end
head the report.

``harmonic bench`` (or ``python -m validation.benchmark``) runs all sections at
full size and writes ``reports/performance.md`` (atomically; ``--out`` is
checked before anything runs); ``--quick`` is a smoke run at small sizes (about
a minute) that prints the report and writes nothing unless ``--out`` is given;
``--repeats N`` overrides each section's repeat count.

Examples
--------
>>> main(["--help"])  # doctest: +ELLIPSIS
usage: harmonic bench ...
0
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .bench import tools as benchtools
from .bench.tools import ROOT, load, release_memory

__all__ = ["main", "SECTIONS", "run_sections", "assemble", "write_report", "machine", "first_touch", "DEFAULT_OUT"]

#: The sections, in report order: modules with ``run(*, quick)`` and ``render(result)``.
SECTIONS = [
    "validation.bench.steady",         # sweeps small and large vs np.linalg.solve, python-control, scipy
    "validation.bench.start",          # import harmonic, harmonic --help, a small sweep, fresh processes
    "validation.bench.window_items",   # the window measure on the paper's 20 cases, vs time stepping
    "validation.bench.window",         # the window measure against n (3 to 40) and F, vs a batched solve
    "validation.bench.study",          # study / montecarlo in memory, chunked, on a LocalCluster
    "validation.bench.excitations",    # respond: a 100-harmonic pulse train, a 3-band random spectrum
    "validation.bench.csv",            # the tidy CSV of a sweep: polars' writer vs the row-by-row writer
    "validation.bench.fit",            # harmonic.fit: ISO z, 9 parameters, one start vs least_squares + FD, 100 starts
    "validation.bench.accuracy",       # kernels and libraries against np.linalg.solve
    "validation.bench.memory",         # peak memory of 5 x 10^6 frequencies
    "validation.bench.exposure",       # a 10-min 3-axis 10 kHz recording: CSV vs polars + sosfilt, in memory
]

#: The committed report, written by a full run without ``--out``.
DEFAULT_OUT = ROOT / "reports" / "performance.md"


# ----------------------------------------------------------------------------- machine


def first_touch(nbytes: int = 64 * 2**20, repeats: int = 5) -> tuple[float, float]:
    """Write bandwidth [GB/s] into fresh (page-faulting) memory and into memory already mapped; medians.

    Every array a sweep returns is fresh memory: on this kind of machine (a VM,
    transparent hugepages on ``madvise``) faulting the pages in costs about as much
    as computing the values, so this bounds what any Dataset-producing code can reach.

    Examples
    --------
    >>> fresh, mapped = first_touch(2**20, 1)
    >>> fresh > 0 and mapped > 0
    True
    """
    fresh, warm = [], []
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
    return statistics.median(fresh), statistics.median(warm)


def _versions() -> dict[str, str]:
    import scipy
    import xarray

    import harmonic

    out = {"harmonic": harmonic.__version__, "numpy": np.__version__, "scipy": scipy.__version__,
           "xarray": xarray.__version__}
    for name, label in (("numba", "numba"), ("control", "control (python-control)"), ("dask", "dask"),
                        ("distributed", "distributed")):
        try:
            out[label] = importlib.import_module(name).__version__
        except ImportError:
            pass
    return out


def machine() -> dict:
    """CPU, cores, memory, versions, BLAS, the environment variables that steer them and the write bandwidth.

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
    info["versions"] = _versions()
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
            "HARMONIC_NUM_THREADS", "HARMONIC_ENGINE")
    info["env"] = {k: os.environ[k] for k in keys if k in os.environ}
    info["first_touch"] = first_touch()
    return info


# ----------------------------------------------------------------------------- report


def run_sections(sections: list[str], *, quick: bool, log=print, bar: bool = False) -> list[tuple[str, dict]]:
    """``(module name, result)`` of each section's ``run(quick=quick)``, in order.

    ``bar``: a tqdm bar over the sections on stderr (the caller asks for it on a terminal only).
    """
    from tqdm.auto import tqdm

    out = []
    with tqdm(total=len(sections), desc="bench", unit="section", file=sys.stderr, leave=False,
              disable=not bar) as progress:
        for name in sections:
            module = importlib.import_module(name)
            progress.set_postfix_str(name.rsplit(".", 1)[-1])
            log(f"harmonic bench: {name.rsplit('.', 1)[-1]}", flush=True)
            out.append((name, module.run(quick=quick)))
            progress.update(1)
    return out


def assemble(results: list[tuple[str, dict]], *, mach: dict, quick: bool, loads: tuple[float, float],
             date: str, seconds: float) -> str:
    """The whole report: the header and machine table, then each section's ``render``.

    Examples
    --------
    >>> text = assemble([], mach={"first_touch": (1.0, 2.0), "versions": {}, "env": {}}, quick=True,
    ...                 loads=(0.5, 0.6), date="today", seconds=1.0)
    >>> text.splitlines()[0], "0.50 at start, 0.60 at end" in text
    ('# Performance', True)
    """
    ft = mach.get("first_touch", (float("nan"), float("nan")))
    head = [
        "# Performance",
        "",
        f"Written by `harmonic bench{' --quick' if quick else ''}` (`python -m validation.benchmark`; "
        f"{'quick' if quick else 'full'} run, {date}, {seconds / 60:.1f} min). Each section measures one thing "
        "(`validation/bench/*.py`); every figure is a ratio to a baseline timed in the same run, each time the "
        "median of repeats (see each section). Regenerate: `harmonic bench --out reports/performance.md`.",
        "",
        "## Machine",
        "",
        "| | |",
        "|---|---|",
        f"| CPU | {mach.get('cpu')} ({mach.get('cores')} usable cores; {mach.get('simd', '')}) |",
        f"| memory | {mach.get('memory', '?')}; transparent hugepages: {mach.get('transparent_hugepage', '?')} |",
        f"| write bandwidth (64 MB) | {ft[0]:.1f} GB/s into fresh memory (page faults), {ft[1]:.1f} GB/s into "
        "mapped memory |",
        f"| load average (1 min) | {loads[0]:.2f} at start, {loads[1]:.2f} at end |",
        f"| Python | {mach.get('python')} ({mach.get('platform')}) |",
        "| versions | " + ", ".join(f"{k} {v}" for k, v in mach.get("versions", {}).items()) + " |",
        f"| BLAS | {mach.get('blas')} |",
        "| environment | " + (", ".join(f"`{k}={v}`" for k, v in mach.get("env", {}).items())
                             or "none of the BLAS/threads variables set") + " |",
        "",
    ]
    body = [importlib.import_module(name).render(result).rstrip("\n") + "\n" for name, result in results]
    return "\n".join(head) + "\n" + "\n".join(body)


def write_report(text: str, path: str | os.PathLike) -> Path:
    """Write ``text`` to ``path`` atomically (a temporary file in the same directory, then renamed).

    On an error nothing changes.

    Examples
    --------
    >>> p = Path(tempfile.mkdtemp()) / "performance.md"
    >>> _ = p.write_text("# old\\n")
    >>> _ = write_report("# Performance\\n\\nnew\\n", p)
    >>> p.read_text()
    '# Performance\\n\\nnew\\n'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text.rstrip("\n") + "\n")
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


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="harmonic bench",
        description="Time harmonic's steady sweeps (small and large, n up to 80) against np.linalg.solve, "
                    "python-control and scipy.signal; start-up in fresh processes; the window measure; design "
                    "studies in memory, chunked and on a local cluster; measure accuracy and memory; write "
                    "reports/performance.md (a --quick run writes nothing unless --out is given).",
        epilog="examples:\n  harmonic bench                           # full run, 10-20 minutes\n"
               "  harmonic bench --quick                   # prints the report, writes nothing\n"
               "  harmonic bench --quick --out /tmp/perf.md\n"
               "  python -m validation.benchmark --repeats 9 --out reports/performance.md",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=None,
                   help="repeats per item, the median reported (default: each section's own, 3 to 9)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="report file (default: reports/performance.md, or nothing with --quick)")
    p.add_argument("--quick", action="store_true",
                   help="smoke run at small sizes, at most 3 repeats; prints the report and writes none unless --out "
                        "is given")
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bar (a bar over the sections shows on stderr when it is a terminal only)")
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
    """Run the sections, print the report and write it; returns the exit status.

    Exit status 2 with one line ``harmonic: error: ...`` on stderr for bad arguments
    or an unwritable ``--out`` (checked before anything runs).
    """
    from harmonic import HarmonicError

    from .cli import check_writable

    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:                        # --help, or a usage error (exit 2)
        return int(exc.code or 0)
    if args.repeats is not None and args.repeats < 1:
        print("harmonic: error: --repeats must be >= 1, got " + str(args.repeats), file=sys.stderr)
        return 2
    out = _target(args)
    if out is not None:
        try:
            out = check_writable(out, directory=False)
        except HarmonicError as e:
            print(f"harmonic: error: {e}", file=sys.stderr)
            return 2
    benchtools.REPEATS = args.repeats
    start, t0 = load(), time.perf_counter()
    date = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    print(f"harmonic bench: {'quick' if args.quick else 'full'} run, {len(SECTIONS)} sections, load {start:.2f}",
          flush=True)
    try:
        mach = machine()
        results = run_sections(SECTIONS, quick=args.quick, bar=not args.quiet and sys.stderr.isatty())
    finally:
        benchtools.REPEATS = None
    text = assemble(results, mach=mach, quick=args.quick, loads=(start, load()), date=date,
                    seconds=time.perf_counter() - t0)
    print(text)
    if out is None:
        print("harmonic bench: quick run, no report written (give --out FILE to write one)")
        return 0
    path = write_report(text, out)
    print(f"harmonic bench: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
