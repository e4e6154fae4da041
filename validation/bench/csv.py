"""Benchmark section: the tidy CSV of a sweep, polars' writer against the row-by-row writer.

``run(quick=...)`` writes the five paper models' sweep (``SIZES``: 2 x 10^4
frequencies, 1.62 x 10^6 rows, about 190 MB) as CSV through :func:`harmonic.io.write`
twice per repeat, round-robin, in one run:

- with the writer harmonic uses (:func:`harmonic.io.csv._write_csv`: polars DataFrames
  of about 10^6 rows, written by polars' multithreaded CSV writer);
- with the baseline swapped in for it: the row-by-row writer harmonic had before
  (:func:`row_writer`: Python's :mod:`csv` module, each number formatted by
  ``repr``), the one a 10^6-frequency sweep took 539 s with.

Both go through the same atomic path (temporary file, fsync, rename), so the
ratio is that of the whole write. The two files are then read back and compared
value by value (every number as the identical double, every string equal).

``render(result)`` gives the markdown section.

Examples
--------
>>> r = {"rows": 1140000, "bytes": 113000000, "new": 0.4, "baseline": 8.0, "repeats": 3,
...      "load": [0.5, 0.6], "mismatches": 0, "frequencies": 20000}
>>> print(render(r).splitlines()[-1])
| rows written per second | 2,850,000 | 142,500 |
"""

from __future__ import annotations

import contextlib
import csv
import os
import statistics
import tempfile
import time

import numpy as np

__all__ = ["run", "render", "row_writer", "compare_files", "SIZES", "TINY", "TITLE"]

TITLE = "CSV output"

#: Frequencies of the five-model sweep written, and repeats, per run size.
SIZES = {"full": {"frequencies": 20_000, "repeats": 3}, "quick": {"frequencies": 2_000, "repeats": 2}}

#: For tests: a small sweep, one repeat.
TINY = {"frequencies": 50, "repeats": 1}

_KINDS = ("inertia", "loss", "elasticity")


def _rows(ds):
    """The tidy rows one by one, every number by ``repr`` (the row-by-row definition of the same layout)."""
    from harmonic.io.csv import _csv_measure, _excitation_label

    head = ("sweep", None, repr(float(ds.attrs["tool_mass"])), _excitation_label(ds), _csv_measure(ds))
    names, segs = ds["point_name"].values, ds["point_segment"].values
    power = {k: ds[k].transpose("variant", "frequency", "point").values for k in (*_KINDS, "share")}
    total = ds["total"].transpose("variant", "frequency").values
    for i, variant in enumerate(ds.variant.values):
        for j, f in enumerate(ds.frequency.values):
            row = (head[0], str(variant), *head[2:], repr(float(f)))
            yield (*row, "total", "", "", "", "", "", repr(float(total[i, j])), "W")
            for k in (*_KINDS, "share"):
                for p, point in enumerate(ds.point.values):
                    if np.isnan(power[k][i, j, p]):
                        continue
                    yield (*row, k, int(point), str(names[i, p]), "", "", str(segs[i, p]),
                           repr(float(power[k][i, j, p])), "%" if k == "share" else "W")


def row_writer(ds, handle, bar=None, checkpoint=None) -> None:
    """The baseline: the tidy CSV written row by row with :mod:`csv` (same signature as ``io._write_csv``)."""
    import io as _io

    from harmonic.io.csv import CSV_COLUMNS

    text = _io.TextIOWrapper(handle, encoding="utf-8", newline="")
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    writer.writerows(_rows(ds))
    text.flush()
    text.detach()


@contextlib.contextmanager
def _baseline_writer():
    from harmonic.io import writer

    new = writer._write_csv
    writer._write_csv = row_writer
    try:
        yield
    finally:
        writer._write_csv = new


def compare_files(a, b) -> tuple[int, int]:
    """(rows, mismatches) of two tidy CSV files: numbers compared as doubles, the rest as text."""
    numeric = (2, 5, 12)
    rows = bad = 0
    with open(a, newline="") as fa, open(b, newline="") as fb:
        ra, rb = csv.reader(fa), csv.reader(fb)
        if next(ra) != next(rb):
            return 0, 1
        for x, y in zip(ra, rb, strict=True):
            rows += 1
            same = all(float(x[i]) == float(y[i]) if i in numeric else x[i] == y[i] for i in range(len(x)))
            bad += not same or len(x) != len(y)
    return rows, bad


def run(*, quick: bool, sizes: dict | None = None) -> dict:
    """Time both writers (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    import harmonic
    from harmonic import io

    from .tools import load, repeats as repeat_count

    s = dict(sizes or SIZES["quick" if quick else "full"])
    reps = repeat_count(s["repeats"], quick=quick)
    ds = harmonic.sweep("all", np.geomspace(1.0, 1000.0, s["frequencies"]))
    times = {"new": [], "baseline": []}
    loads = [load()]
    with tempfile.TemporaryDirectory() as d:
        new_path, old_path = os.path.join(d, "new.csv"), os.path.join(d, "old.csv")
        io.write(ds, new_path)                                    # warm-up: polars imported, pages mapped
        for _ in range(reps):                                     # round-robin: both see the same machine
            t = time.perf_counter()
            io.write(ds, new_path)
            times["new"].append(time.perf_counter() - t)
            with _baseline_writer():
                t = time.perf_counter()
                io.write(ds, old_path)
                times["baseline"].append(time.perf_counter() - t)
        rows, mismatches = compare_files(new_path, old_path)
        size = os.path.getsize(new_path)
    loads.append(load())
    return {"rows": rows, "bytes": size, "frequencies": s["frequencies"], "repeats": reps, "load": loads,
            "new": statistics.median(times["new"]), "baseline": statistics.median(times["baseline"]),
            "mismatches": mismatches}


def render(result: dict) -> str:
    """The benchmark section as markdown (heading ``## CSV output``)."""
    r = result
    ratio = r["baseline"] / r["new"]
    return "\n".join([
        f"## {TITLE}",
        "",
        f"The five paper models x {r['frequencies']:,} frequencies written as tidy CSV by `harmonic.io.write` "
        f"({r['rows']:,} rows, {r['bytes'] / 1e6:.0f} MB), median of {r['repeats']} round-robin repeats, "
        f"load {r['load'][0]:.2f} to {r['load'][-1]:.2f}. Baseline: the row-by-row `csv` writer "
        "(`repr` of every number) through the same atomic path. The two files agree value by value: "
        f"{r['mismatches']} mismatching rows.",
        "",
        "| | polars writer | row-by-row baseline |",
        "|---|---:|---:|",
        f"| time [s] | {r['new']:.2f} | {r['baseline']:.2f} |",
        f"| speed-up | **{ratio:.1f}x** | 1x |",
        f"| rows written per second | {r['rows'] / r['new']:,.0f} | {r['rows'] / r['baseline']:,.0f} |",
        "",
    ])
