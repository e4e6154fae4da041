"""Sweep results on disk: NetCDF (lossless) and tidy CSV (for spreadsheets), written atomically.

Formats, chosen by the suffix of the path:

- ``.nc``: NetCDF-4 through xarray's ``h5netcdf`` engine. Everything in the
  Dataset is kept: variables, coordinates and all attributes. NetCDF has no
  complex type, so each complex variable (``displacement``) is stored with an
  extra trailing dimension ``complex = ["real", "imag"]`` and the variable
  attribute ``complex_encoding = "real_imag"``; :func:`read` (alias
  :func:`open_sweep`) turns it back into the complex variable. Any NetCDF reader
  opens the file as it is (``xarray.open_dataset(path)`` included).
- ``.csv``: tidy long form, one row per (variant, frequency, point, kind) with the
  columns ``variant, frequency_Hz, point, point_name, kind, rms_power_W, share_percent,
  measure``: ``kind`` is ``inertia``, ``loss`` or ``elasticity``, ``rms_power_W`` the
  RMS power [W] of that kind at the point, ``share_percent`` the point's share of the
  total power [%] (eq. 4.9, the same on the three rows of a point) and ``measure``
  the global ``measure`` attribute (``steady`` or ``window 300 s``). Points a variant
  does not have are left out. The complex displacement is not written to CSV.
  Written by polars (every number in the shortest form that reads back to the
  identical double), in pieces of about 10^6 rows.

Writes are atomic: the data go to a temporary file in the target directory,
which replaces the target only when complete (:func:`os.replace`); on any error
no file is left behind.
"""

from __future__ import annotations

import csv
import math
import os
import secrets
import signal
import stat
import sys
import threading
from pathlib import Path

import numpy as np

import xarray as xr
from .errors import HarmonicError
from .sweep import SWEEP_VARIABLES, check_sweep   # the sweep's data contract (re-exported)
from .limits import check_memory, format_bytes

__all__ = ["write", "read", "open_sweep", "encode", "decode", "check_target", "check_sweep", "publish",
           "remove_stale", "SWEEP_VARIABLES",
           "estimate_bytes", "declared_bytes", "SUFFIXES", "COMPLEX_DIM", "NO_SPACE", "TOO_LARGE"]

#: Suffixes :func:`write` understands.
SUFFIXES = (".nc", ".csv", ".zarr")

#: Name of the extra dimension holding the real and imaginary parts in NetCDF.
COMPLEX_DIM = "complex"

_CSV_COLUMNS = ("variant", "frequency_Hz", "point", "point_name", "kind", "rms_power_W", "share_percent",
                "measure")
_KINDS = ("inertia", "loss", "elasticity")
_SWEEP_DIMS = ("variant", "frequency", "point")


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise HarmonicError(f"out: unknown file suffix {path.suffix or '(none)'!r} in {str(path)!r} "
                            f"(use {', '.join(SUFFIXES[:-1])} or {SUFFIXES[-1]})")
    return suffix


def check_target(path: str | os.PathLike) -> Path:
    """Check before any work that ``path`` can be written: a known suffix, an existing directory.

    Raises :class:`HarmonicError` naming the path; returns it as a Path.

    Examples
    --------
    >>> check_target("results/out.xlsx")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: out: unknown file suffix '.xlsx' in 'results/out.xlsx' (use .nc, .csv or .zarr)
    """
    path = Path(path)
    _suffix(path)
    directory = path.parent if str(path.parent) else Path(".")
    if path.is_dir() and path.suffix.lower() != ".zarr":
        raise HarmonicError(f"out: {str(path)!r} is a directory, give a file name ending in {path.suffix}")
    if not directory.is_dir():
        raise HarmonicError(f"out: cannot write {str(path)!r}: directory {str(directory)!r} does not exist")
    if not os.access(directory, os.W_OK):
        raise HarmonicError(f"out: cannot write {str(path)!r}: directory {str(directory)!r} is not writable")
    return path


def _require_h5py() -> None:
    """NetCDF-4 through h5netcdf needs h5py; say so in one line if it is missing."""
    try:
        import h5py  # noqa: F401
    except ImportError:
        raise HarmonicError("NetCDF files need the h5py package (pip install h5py), or write .csv") from None


def encode(ds: xr.Dataset) -> xr.Dataset:
    """The Dataset as NetCDF can store it: complex variables split on a ``complex`` dimension.

    A complex variable ``x`` (dims ``d``) becomes a float variable with dims
    ``(*d, "complex")``, ``x[..., 0]`` the real and ``x[..., 1]`` the imaginary part,
    and the attribute ``complex_encoding = "real_imag"``. Unicode string arrays
    stay as they are (NetCDF-4 variable-length strings).

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> ds = xr.Dataset({"z": ("f", np.array([1 + 2j]), {"units": "m"})})
    >>> enc = encode(ds)
    >>> enc.z.dims, enc.z.values.tolist(), enc.z.attrs["complex_encoding"]
    (('f', 'complex'), [[1.0, 2.0]], 'real_imag')
    """
    out = ds.copy()
    for name, var in ds.variables.items():
        if np.iscomplexobj(var.values):
            if name in ds.coords:
                raise HarmonicError(f"cannot store complex coordinate {name!r} in NetCDF")
            parts = np.stack([var.values.real, var.values.imag], axis=-1)
            out[name] = xr.Variable((*var.dims, COMPLEX_DIM), parts,
                                    {**var.attrs, "complex_encoding": "real_imag"})
    if COMPLEX_DIM in out.dims:
        out = out.assign_coords({COMPLEX_DIM: (COMPLEX_DIM, ["real", "imag"],
                                               {"long_name": "Part of a complex value"})})
    return out


def decode(ds: xr.Dataset) -> xr.Dataset:
    """Inverse of :func:`encode`: rebuild complex variables, drop the ``complex`` dimension.

    String arrays read back as Python objects are turned into numpy unicode arrays,
    so ``decode(read_back)`` is identical to the Dataset that was written.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> ds = xr.Dataset({"z": ("f", np.array([1 + 2j, -3j]), {"units": "m"})})
    >>> xr.testing.assert_identical(decode(encode(ds)), ds)
    """
    out = ds.copy()
    for name, var in ds.variables.items():
        if "complex_encoding" in var.attrs:
            if var.attrs["complex_encoding"] != "real_imag" or not var.dims or var.dims[-1] != COMPLEX_DIM \
                    or var.shape[-1] != 2 or var.dtype.kind != "f":
                raise HarmonicError(f"variable {name!r}: complex_encoding {var.attrs['complex_encoding']!r} needs "
                                    f"real numbers with a last dimension {COMPLEX_DIM!r} of size 2")
            values = var.values[..., 0] + 1j * var.values[..., 1]
            attrs = {k: v for k, v in var.attrs.items() if k != "complex_encoding"}
            out[name] = xr.Variable(var.dims[:-1], values, attrs)
    if COMPLEX_DIM in out.variables:
        out = out.drop_vars(COMPLEX_DIM)
    for name, var in out.variables.items():
        if var.dtype == object and all(isinstance(v, str) for v in var.values.ravel()):
            strings = np.asarray(var.values.tolist(), dtype=str).reshape(var.shape)
            if name in out.indexes:
                out = out.assign_coords({name: (var.dims, strings, var.attrs)})
            else:
                out[name] = xr.Variable(var.dims, strings, var.attrs)
    return out


def _csv_measure(ds: xr.Dataset) -> str:
    measure = str(ds.attrs.get("measure", ""))
    if measure == "window" and "window" in ds.attrs:
        measure = f"window {float(ds.attrs['window']):g} s"
    return measure


def _csv_frames(ds: xr.Dataset, *, rows_per_chunk: int = 1_000_000):
    """The tidy CSV rows of a sweep (see the module docstring) as polars DataFrames of about ``rows_per_chunk`` rows.

    The string columns are gathered from the distinct names by index, the numbers
    are float64 columns; polars' CSV writer (:func:`_write_csv`) formats every
    float in the shortest form that reads back to the identical double (``16.0``,
    ``0.00009994803650234788``, ``1e-7``) and quotes a field only where it must.
    Rows in the order variant, frequency, point, kind; memory bounded by the chunk
    whatever the size of the sweep.
    """
    import polars as pl

    measure = _csv_measure(ds)
    power = np.stack([ds[k].transpose("variant", "frequency", "point").values for k in _KINDS], axis=-1)
    share = ds["share"].transpose("variant", "frequency", "point").values
    names = (ds["point_name"].transpose("variant", "point").values if "point_name" in ds.coords
             else np.full((ds.sizes["variant"], ds.sizes["point"]), "", dtype=object))
    V, F, P = share.shape
    frequency = np.asarray(ds.frequency.values, dtype=float)
    points = np.asarray(ds.point.values).astype(np.int64)
    kinds = pl.Series(_KINDS)
    step = max(1, rows_per_chunk // max(1, 3 * P))
    for i in range(V):                                              # row order: variant, frequency, point
        point_names = pl.Series([str(n) for n in names[i]])
        for j0 in range(0, F, step):
            j1 = min(F, j0 + step)
            keep = ~np.isnan(power[i, j0:j1, :, 0])                 # points a variant does not have: left out
            fi, pi = np.nonzero(keep)
            if fi.size == 0:
                continue
            row = np.repeat(np.arange(fi.size), 3)                  # each (frequency, point) on three rows
            point = pi[row]
            frame = pl.DataFrame({
                "variant": pl.repeat(str(ds.variant.values[i]), row.size, eager=True),
                "frequency_Hz": frequency[j0 + fi[row]],
                "point": points[point],
                "point_name": point_names.gather(point),
                "kind": kinds.gather(np.tile(np.arange(3), fi.size)),
                "rms_power_W": power[i, j0:j1][keep].ravel(),
                "share_percent": share[i, j0:j1][keep][row],
                "measure": pl.repeat(measure, row.size, eager=True),
            })
            yield frame


#: Datasets other than sweeps that have a tidy CSV: ``attrs["kind"]`` -> the module with ``CSV_COLUMNS`` and ``csv_rows``.
_TIDY = {"responses": ".responses", "respond": ".respond"}


def _check_csv(ds: xr.Dataset) -> None:
    """Raise a one-line HarmonicError unless ``ds`` is a sweep (or a responses/respond Dataset) the tidy CSV can hold."""
    if ds.attrs.get("kind") in _TIDY:
        return
    missing = [v for v in (*_KINDS, "share") if v not in ds]
    if missing:
        raise HarmonicError(f"CSV needs a sweep Dataset; variable {missing[0]!r} is missing")
    extra = [str(d) for d in ds.dims if d not in _SWEEP_DIMS and d != COMPLEX_DIM]
    if extra:
        raise HarmonicError(f"CSV is written for sweeps only (dims {', '.join(_SWEEP_DIMS)}); this Dataset has "
                            f"extra dims ({', '.join(extra)}): write .nc")


def _write_csv(ds: xr.Dataset, handle, bar=None, checkpoint=None) -> None:
    """Write the tidy CSV of ``ds`` to the binary file ``handle``; ``bar(bytes)`` and ``checkpoint()`` after each piece."""
    kind = _TIDY.get(ds.attrs.get("kind"))
    if kind is not None:                          # a responses or respond Dataset: its own tidy rows
        import importlib
        import io as _io

        module = importlib.import_module(kind, __package__)
        text = _io.TextIOWrapper(handle, encoding="utf-8", newline="")
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(module.CSV_COLUMNS)
        writer.writerows(module.csv_rows(ds))
        text.flush()
        text.detach()
        return
    handle.write((",".join(_CSV_COLUMNS) + "\n").encode())
    for frame in _csv_frames(ds):
        frame.write_csv(handle, include_header=False, line_terminator="\n")
        if bar is not None:
            bar(handle.tell())
        if checkpoint is not None:
            checkpoint()


def _is_lazy(ds: xr.Dataset) -> bool:
    return any(v.chunks is not None for v in ds.variables.values())


def estimate_bytes(ds: xr.Dataset, suffix: str = ".nc") -> int:
    """Estimated size [bytes] of the file :func:`write` makes of ``ds``.

    ``.nc`` and ``.zarr``: the arrays (strings counted as 8 bytes each); ``.csv``:
    110 bytes a row.

    Examples
    --------
    >>> import harmonic
    >>> ds = harmonic.sweep("iso10068-z", [16.0, 30.0])
    >>> 100 < estimate_bytes(ds) < 5000, estimate_bytes(ds, ".csv")
    (True, 2080)
    """
    if suffix == ".csv":
        if ds.attrs.get("kind") in _TIDY:           # about 12 rows per point and per variant and frequency/excitation
            return 80 * 12 * int(np.prod([n for d, n in ds.sizes.items() if d in ("variant", "frequency", "point",
                                                                                   "excitation")])) + 100
        rows = 3 * int(np.count_nonzero(~np.isnan(ds["inertia"].values))) if "inertia" in ds else 0
        return 110 * rows + 100
    total = 0
    for var in ds.variables.values():
        itemsize = 8 if var.dtype.kind in "OU" else var.dtype.itemsize
        total += int(np.prod(var.shape, dtype=float)) * itemsize
    return total


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(path: str | os.PathLike) -> list[Path]:
    """Remove the temporary files of writes to ``path`` whose process is gone; return what was removed.

    Temporary files are named ``.<name>.<pid>.<hex>.tmp`` in the target's
    directory. One whose process no longer exists is a leftover (after a
    ``SIGKILL`` or a power cut) and is deleted by the next write to the same place.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> open(os.path.join(d, ".out.nc.999999999.ab12.tmp"), "w").close()     # a pid that cannot exist
    >>> [p.name for p in remove_stale(os.path.join(d, "out.nc"))], os.listdir(d)
    (['.out.nc.999999999.ab12.tmp'], [])
    """
    import re

    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    pattern = re.compile(rf"^\.{re.escape(path.name)}\.(\d+)\.[0-9a-f]+\.tmp$")
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for entry in entries:
        match = pattern.match(entry.name)
        if match is None or int(match.group(1)) == os.getpid() or _alive(int(match.group(1))):
            continue
        _remove(Path(entry.path))
        if not os.path.lexists(entry.path):
            removed.append(Path(entry.path))
    return removed


def _free_space(directory: Path) -> tuple[float, float]:
    """(bytes free on the device of ``directory``, the file size limit RLIMIT_FSIZE); inf where unknown."""
    free = limit = math.inf
    try:
        st = os.statvfs(directory)
        free = float(st.f_bavail * st.f_frsize)
    except (OSError, AttributeError):      # pragma: no cover - not POSIX
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if soft != resource.RLIM_INFINITY:
            limit = float(soft)
    except (ImportError, OSError, ValueError):   # pragma: no cover - not POSIX
        pass
    return free, limit


#: Causes of a failed write that :func:`write` names in its one-line error.
NO_SPACE, TOO_LARGE = "no space left on device", "file size limit exceeded"


def _check_space(path: Path, directory: Path, nbytes: int) -> None:
    """Refuse before writing what cannot fit: the free space on the device, the file size limit."""
    free, limit = _free_space(directory)
    if nbytes > free:
        raise HarmonicError(f"out: cannot write {str(path)!r}: {NO_SPACE} (the file needs about "
                            f"{format_bytes(nbytes)}, {format_bytes(free)} free): free some space or write "
                            "elsewhere")
    if nbytes > limit:
        raise HarmonicError(f"out: cannot write {str(path)!r}: {TOO_LARGE} (the file needs about "
                            f"{format_bytes(nbytes)}, the limit, ulimit -f, is {format_bytes(limit)})")


def _cause(exc: BaseException | None, tmp: Path, directory: Path) -> str | None:
    """The plain cause of a failed write: an errno in the exception chain, else what the device says now."""
    import errno

    seen = set()
    first = exc
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        text = str(exc)
        if (isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)) or "errno = 28" in text \
                or "No space left" in text:
            return NO_SPACE
        if (isinstance(exc, OSError) and exc.errno == errno.EFBIG) or "errno = 27" in text \
                or "File too large" in text:
            return TOO_LARGE
        exc = exc.__cause__ or exc.__context__
    free, limit = _free_space(directory)
    try:
        size = os.stat(tmp).st_size
    except OSError:
        size = 0
    if free < (1 << 20):
        return NO_SPACE
    if size and size >= limit - (1 << 16):
        return TOO_LARGE
    if isinstance(first, OSError):
        return first.strerror or str(first)
    return None


def _fsync(path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError:                       # pragma: no cover - some file systems refuse a directory fsync
        pass
    finally:
        os.close(fd)


def _serialise(ds: xr.Dataset, suffix: str, tmp: Path, bar=None, checkpoint=None) -> None:
    """Write ``ds`` to the temporary ``tmp`` in the format of ``suffix``, then fsync it.

    ``bar`` (CSV progress) and ``checkpoint`` (CSV: delivers a pending signal) are called after each piece.
    """
    if suffix == ".csv":
        with open(tmp, "wb") as handle:
            _write_csv(ds, handle, bar, checkpoint)
            handle.flush()
            os.fsync(handle.fileno())
        return
    if suffix == ".zarr":
        encode(ds).to_zarr(tmp, mode="w", zarr_format=2)     # v2: a stable spec for fixed-length strings
        for root, _, files in os.walk(tmp):
            for name in files:
                _fsync(os.path.join(root, name))
        return
    encode(ds).to_netcdf(tmp, engine="h5netcdf")
    _fsync(tmp)


_SIGNALS = {getattr(signal, s) for s in ("SIGINT", "SIGTERM") if hasattr(signal, s)}


def _mask(how) -> None:
    """Block or unblock SIGINT and SIGTERM; unblocking raises a signal that came meanwhile (its handler runs)."""
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(how, _SIGNALS)


class _WriterCrashed(Exception):
    """The writer process died without a report (a crash inside the HDF5 library)."""


def _child(ds, suffix, tmp, pipe) -> None:   # pragma: no cover - runs in the forked writer
    """The forked writer: SIGINT/SIGTERM stay blocked (the parent decides), SIGXFSZ ignored; never returns."""
    code = 1
    try:
        if hasattr(signal, "SIGXFSZ"):
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)     # over ulimit -f, write() fails with EFBIG
        try:
            import ctypes

            ctypes.CDLL(None).prctl(1, signal.SIGKILL)          # Linux PR_SET_PDEATHSIG: die with the parent
        except (OSError, AttributeError):
            pass
        _serialise(ds, suffix, tmp)
        code = 0
    except BaseException as e:                                  # noqa: BLE001 - reported to the parent
        import pickle
        import traceback

        try:
            payload = pickle.dumps((e, traceback.format_exc()))
        except Exception:                                        # noqa: BLE001 - cannot pickle it
            payload = pickle.dumps((RuntimeError(f"{type(e).__name__}: {e}"), traceback.format_exc()))
        try:
            os.write(pipe, payload)
        except OSError:
            pass
    finally:
        os._exit(code)


def _read_all(fd: int) -> bytes:
    chunks = []
    while True:
        block = os.read(fd, 1 << 16)
        if not block:
            return b"".join(chunks)
        chunks.append(block)


def _wait(pid: int, tmp: Path, bar) -> int:
    """Wait for the writer; with a ``bar`` (see :func:`_bar`), show the size of ``tmp`` meanwhile."""
    import time

    if bar is None:
        return os.waitpid(pid, 0)[1]
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return status
        try:
            bar(os.stat(tmp).st_size)
        except OSError:
            pass
        time.sleep(0.1)


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass


def _run_writer(ds, suffix, tmp: Path, bar) -> None:
    """Serialise into ``tmp`` in a forked process: a crash or a signal inside the HDF5 library cannot hurt us.

    Called with SIGINT and SIGTERM blocked; unblocks them while waiting and
    returns with them blocked again. An interrupt kills the writer and propagates.
    """
    import warnings

    read_end, write_end = os.pipe()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)    # fork with threads: the child starts none
            pid = os.fork()
    except OSError:                                               # no memory to fork: write in this process
        os.close(read_end)
        os.close(write_end)
        _in_process(ds, suffix, tmp)
        return
    if pid == 0:                                                  # pragma: no cover - the child
        os.close(read_end)
        _child(ds, suffix, tmp, write_end)
    os.close(write_end)
    try:
        try:
            _mask(signal.SIG_UNBLOCK)          # an interrupt lands here, while the child writes
            status = _wait(pid, tmp, bar)
        finally:
            _mask(signal.SIG_BLOCK)
    except BaseException:
        _kill(pid)
        os.close(read_end)
        raise
    payload = _read_all(read_end)
    os.close(read_end)
    if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0:
        return
    if payload:
        import pickle

        exc, trace = pickle.loads(payload)
        if not isinstance(exc, OSError) and hasattr(exc, "add_note"):
            exc.add_note("in the file writer process:\n" + trace)
        raise exc
    raise _WriterCrashed(f"signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status)
                         else f"status {os.WEXITSTATUS(status)}")


def _deliver_pending() -> None:
    """Run the handler of a SIGINT or SIGTERM that came while they were blocked here, in this frame.

    The pending signal is taken (``sigtimedwait``) and its Python handler called
    directly, so that what it raises (``KeyboardInterrupt``, the CLI's interrupt)
    starts from this frame, never from a callback that happens to be running; a
    signal with the default action is let through (it ends the process).
    """
    if not hasattr(signal, "sigtimedwait"):          # pragma: no cover - not on Linux
        _mask(signal.SIG_UNBLOCK)
        _mask(signal.SIG_BLOCK)
        return
    for sig in sorted(_SIGNALS & signal.sigpending()):
        signal.sigtimedwait([sig], 0)
        _act_on(sig)


def _act_on(sig: int) -> None:
    """Do what the installed handler of ``sig`` does, from this frame: call it, or let the default action end us."""
    handler = signal.getsignal(sig)
    if callable(handler):
        handler(sig, None)
    elif handler != signal.SIG_IGN:
        _mask(signal.SIG_UNBLOCK)
        os.kill(os.getpid(), sig)


class _Deferred:
    """SIGINT and SIGTERM recorded by a handler that does not raise, and raised later at a checkpoint.

    Blocking the signals in this thread is not enough while other threads run
    (BLAS, polars): the signal lands in one of them and Python then runs its
    handler in the main thread wherever that is, a finalizer or an import lock's
    callback included, which ignores what the handler raises. Installed in the main
    thread only; :meth:`checkpoint` puts the old handlers back and calls the old
    handler of the first recorded signal, in the caller's frame.
    """

    def __init__(self):
        self.caught: list[int] = []
        self.old = None

    def _record(self, signum, frame):
        self.caught.append(signum)

    def install(self) -> None:
        if not _main_thread():
            return
        old = {s: signal.signal(s, self._record) for s in _SIGNALS}
        if self.old is None:
            self.old = old

    def restore(self) -> None:
        if self.old is not None:
            for s, handler in self.old.items():
                signal.signal(s, handler)
            self.old = None

    def checkpoint(self) -> None:
        _deliver_pending()
        if self.caught:
            self.restore()
            _act_on(self.caught[0])


def _serialise_csv(ds, tmp: Path, bar=None) -> None:
    """Serialise CSV here with SIGINT and SIGTERM deferred (:class:`_Deferred`) and raised between pieces."""
    deferred = _Deferred()
    deferred.install()
    try:
        import polars  # noqa: F401  - it hooks SIGINT at import: the handlers are installed again after it

        deferred.install()
        _serialise(ds, ".csv", tmp, bar, checkpoint=deferred.checkpoint)
        deferred.checkpoint()
    finally:
        deferred.restore()


def _in_process(ds, suffix, tmp: Path, bar=None) -> None:
    """Serialise in this process (CSV, dask-backed data, no fork), SIGXFSZ ignored meanwhile.

    CSV is written with SIGINT and SIGTERM deferred (:func:`_serialise_csv`) and
    raised between pieces, at most about 10^6 rows late.
    """
    xfsz = getattr(signal, "SIGXFSZ", None)
    old = signal.signal(xfsz, signal.SIG_IGN) if xfsz and _main_thread() else None
    try:
        if suffix == ".csv":
            _serialise_csv(ds, tmp, bar)
            return
        try:
            _mask(signal.SIG_UNBLOCK)
            _serialise(ds, suffix, tmp, bar)
        finally:
            _mask(signal.SIG_BLOCK)
    finally:
        if old is not None:
            signal.signal(xfsz, old)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class _Terminate(BaseException):
    """SIGTERM during a library caller's write: clean up, then die of SIGTERM as the default would."""


def _on_term(signum, frame):
    raise _Terminate()


def _remove(tmp: Path) -> None:
    try:
        if tmp.is_dir() and not tmp.is_symlink():
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)
        else:
            os.unlink(tmp)
    except OSError:
        pass


def _bar(total: int, path: Path):
    """A progress callback over bytes (tqdm on stderr, shown after 2 s): ``bar(n)``; ``bar(None)`` closes it."""
    from tqdm.auto import tqdm

    state = {}

    def update(n):
        if n is None:
            if "bar" in state:
                state["bar"].close()
            return
        if "bar" not in state:
            state["bar"] = tqdm(total=total, unit="B", unit_scale=True, desc=f"writing {path.name}", delay=2.0,
                                leave=False, file=sys.stderr)
        bar = state["bar"]
        bar.update(max(0, min(int(n), total) - bar.n))      # update() respects the delay; refresh() would not

    return update


def _require(module: str, message: str) -> None:
    try:
        __import__(module)
    except ImportError:
        raise HarmonicError(message) from None


def write(ds: xr.Dataset, path: str | os.PathLike, *, progress: bool = False) -> Path:
    """Write a Dataset to ``path`` (``.nc``, ``.csv`` or ``.zarr``): atomic, safe against signals and a full disk.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`harmonic.sweep` (dims variant, frequency, point); a study
        for ``.nc`` or ``.zarr``.
    path : str or path-like
        Target file; the suffix chooses the format (see the module docstring).
    progress : bool, keyword-only
        A progress bar (tqdm, on stderr) over the bytes written, if the write takes
        more than 2 s.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    HarmonicError
        ``ds`` is not a Dataset; unknown suffix; the directory cannot be written (the
        message names the path); ``.csv`` for a Dataset with dims beyond (variant,
        frequency, point), e.g. a study (write ``.nc``); the file does not fit on the
        device or under the file size limit (``ulimit -f``), checked before writing
        and named after a failure ("no space left on device", "file size limit
        exceeded"). No file is created or changed in any of these cases.
    KeyboardInterrupt
        SIGINT during the write (SIGTERM too under the CLI's handler): the temporary
        file is removed, the old file untouched. A signal that comes after the new
        file is in place is raised with the attribute ``harmonic_written = path``.

    Notes
    -----
    The file is serialised by a forked process into ``.<name>.<pid>.<hex>.tmp`` next
    to the target and fsync'ed; it is renamed onto the target with SIGINT and
    SIGTERM blocked, and the directory is fsync'ed. A crash inside the HDF5 library
    (as on a full disk) or an interrupt arriving inside it only ends the writer. A
    library caller's SIGTERM (default handler) removes the temporary file, then
    ends the process as SIGTERM would. After a ``SIGKILL`` the next write to the same
    place removes the leftover (:func:`remove_stale`). CSV (polars' multithreaded
    writer, whose thread pool does not survive a ``fork``), dask-backed data, or no
    ``fork``, are serialised in this process.

    Examples
    --------
    >>> import tempfile, os, harmonic
    >>> d = tempfile.mkdtemp()
    >>> ds = harmonic.sweep("iso10068-z", [16.0, 90.0])
    >>> p = write(ds, os.path.join(d, "sweep.nc"))
    >>> xr.testing.assert_identical(read(p), ds)
    >>> print(open(write(ds, os.path.join(d, "sweep.csv"))).readline().strip())
    variant,frequency_Hz,point,point_name,kind,rms_power_W,share_percent,measure
    """
    if not isinstance(ds, xr.Dataset):
        raise HarmonicError(f"write takes an xarray.Dataset, got {type(ds).__name__}")
    path = Path(path)
    suffix = _suffix(path)
    if suffix == ".csv":
        _check_csv(ds)
    elif suffix == ".zarr":
        _require("zarr", "out: Zarr stores need the zarr package (pip install zarr), or write .nc")
    else:
        _require_h5py()
    directory = path.parent if str(path.parent) else Path(".")
    if path.is_dir() and suffix != ".zarr":
        raise HarmonicError(f"out: {str(path)!r} is a directory, give a file name ending in {suffix}")
    if not directory.is_dir():
        raise HarmonicError(f"out: cannot write {str(path)!r}: directory {str(directory)!r} does not exist")
    remove_stale(path)
    nbytes = estimate_bytes(ds, suffix)
    _check_space(path, directory, nbytes)
    bar = _bar(nbytes, path) if progress else None
    old_term = None
    tmp = directory / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    committed = False
    _mask(signal.SIG_BLOCK)
    try:
        if _main_thread() and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
            old_term = signal.signal(signal.SIGTERM, _on_term)     # installed while the signal is blocked
        try:
            if suffix != ".zarr":
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        except OSError as e:
            cause = _cause(e, tmp, directory) or e.strerror or str(e)
            raise HarmonicError(f"out: cannot write {str(path)!r}: {cause}") from None
        try:
            if suffix == ".csv" or _is_lazy(ds) or not hasattr(os, "fork"):
                _in_process(ds, suffix, tmp, bar)         # CSV: polars' thread pool must not cross a fork
            else:
                _run_writer(ds, suffix, tmp, bar)
        except (OSError, _WriterCrashed) as e:
            cause = _cause(e, tmp, directory)
            if cause is None:
                cause = f"the file writer stopped ({e})"
            raise HarmonicError(f"out: cannot write {str(path)!r}: {cause}") from None
        except Exception as e:                       # an HDF5 error whose cause is a full disk
            if _cause(e, tmp, directory) in (NO_SPACE, TOO_LARGE):
                raise HarmonicError(f"out: cannot write {str(path)!r}: {_cause(e, tmp, directory)}") from None
            raise
        _deliver_pending()              # a signal that came meanwhile is raised here, before any rename
        publish(tmp, path)
        committed = True
        _fsync(directory)
        try:
            _deliver_pending()
            _mask(signal.SIG_UNBLOCK)
        except BaseException as e:
            e.harmonic_written = path   # the new file is complete and in place
            raise
    except BaseException as e:
        _mask(signal.SIG_BLOCK)
        if not committed:
            _remove(tmp)
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
            old_term = None
        _mask(signal.SIG_UNBLOCK)
        if isinstance(e, _Terminate):
            os.kill(os.getpid(), signal.SIGTERM)    # die of SIGTERM, as without us, the old file whole
        raise
    finally:
        if bar is not None:
            bar(None)
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
    return path


def _umask() -> int:
    """The process's umask: from ``/proc/self/status`` (Linux), else set and restored (not thread-safe)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def publish(tmp: str | os.PathLike, path: str | os.PathLike) -> Path:
    """Move the finished temporary file ``tmp`` onto ``path`` (atomic), with the mode a new file would get.

    A temporary file is created readable by the owner only (0600); the result
    gets the permissions of any file the user creates (``0666`` less the umask),
    or keeps those of the file it replaces. A directory (a Zarr store) replaces
    an old one by two renames (the old one is removed after).

    Examples
    --------
    >>> import tempfile, os, stat
    >>> d = tempfile.mkdtemp()
    >>> fd, tmp = tempfile.mkstemp(dir=d); os.close(fd)
    >>> old = os.umask(0o022)
    >>> oct(stat.S_IMODE(os.stat(publish(tmp, os.path.join(d, "out.nc"))).st_mode))
    '0o644'
    >>> _ = os.umask(old)
    """
    path = Path(path)
    tmp = Path(tmp)
    if tmp.is_dir():
        if path.is_dir() and not path.is_symlink():
            trash = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
            os.replace(path, trash)
            os.replace(tmp, path)
            _remove(trash)
        else:
            os.replace(tmp, path)
        return path
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = 0o666 & ~_umask()
    os.chmod(tmp, mode)
    os.replace(tmp, path)
    return path


def declared_bytes(path: str | os.PathLike) -> int:
    """Bytes the arrays of a NetCDF-4 (HDF5) file declare, read from its metadata alone (no data read).

    A few kB of file can declare arrays of terabytes (compressed or never
    written chunks); :func:`read` sizes them with this before loading anything.

    Examples
    --------
    >>> import tempfile, os, harmonic
    >>> p = write(harmonic.sweep("iso10068-z", [16.0]), os.path.join(tempfile.mkdtemp(), "s.nc"))
    >>> 0 < declared_bytes(p) < 10_000
    True
    """
    import h5py

    total = 0

    def visit(name, obj):
        nonlocal total
        if isinstance(obj, h5py.Dataset) and obj.shape is not None:
            itemsize = 8 if obj.dtype.kind == "O" else obj.dtype.itemsize
            total += int(np.prod(obj.shape, dtype=float)) * max(itemsize, 1)

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return total


def _check_readable(path: Path, suffixes=(".nc",)) -> None:
    """One-line errors for what is not a file of ours: missing, a directory, a FIFO or device, a wrong suffix."""
    if path.is_dir() and path.suffix.lower() != ".zarr":
        raise HarmonicError(f"file {str(path)!r} is a directory, not a sweep file (give a .nc file)")
    if not os.path.lexists(path) or not path.exists():
        raise HarmonicError(f"file {str(path)!r} not found")
    if path.suffix.lower() not in suffixes:
        raise HarmonicError(f"file {str(path)!r}: can only read NetCDF sweep files (.nc)")
    if path.suffix.lower() != ".zarr" and not stat.S_ISREG(os.stat(path).st_mode):
        raise HarmonicError(f"file {str(path)!r} is not a regular file")


def read(path: str | os.PathLike) -> xr.Dataset:
    """Read a Dataset written by :func:`write` (``.nc``, or a ``.zarr`` store), complex values decoded, into memory.

    The arrays the file declares are sized first (:func:`declared_bytes`); beyond
    the available memory the read is refused in one line before anything is
    loaded. Raises :class:`HarmonicError` naming the path if it is missing, a
    directory, not a regular file or not a NetCDF file.

    Examples
    --------
    >>> read("no-such-file.nc")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: file 'no-such-file.nc' not found
    """
    path = Path(path)
    _check_readable(path, (".nc", ".zarr"))
    if path.suffix.lower() == ".zarr":
        _require("zarr", "Zarr stores need the zarr package (pip install zarr)")
        try:
            with xr.open_zarr(path) as ds:
                check_memory(sum(v.nbytes for v in ds.variables.values()), what=f"reading {str(path)!r}",
                             hint="the store declares arrays larger than the memory; open it lazily with "
                                  "xarray.open_zarr")
                return decode(ds.load())
        except (OSError, ValueError, KeyError) as e:
            raise HarmonicError(f"file {str(path)!r} is not a readable Zarr store ({type(e).__name__})") from None
    _require_h5py()
    try:
        nbytes = declared_bytes(path)
    except (OSError, ValueError, TypeError) as e:
        raise HarmonicError(f"file {str(path)!r} is not a readable NetCDF file ({type(e).__name__})") from None
    check_memory(nbytes, what=f"reading {str(path)!r}",
                 hint="the file declares arrays larger than the memory; open it lazily with xarray.open_dataset")
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except (OSError, ValueError, TypeError, KeyError, AttributeError, IndexError) as e:
        raise HarmonicError(f"file {str(path)!r} is not a readable NetCDF file ({type(e).__name__})") from None
    try:
        return decode(ds)
    except HarmonicError as e:
        raise HarmonicError(f"file {str(path)!r}: {e}") from None


#: Alias of :func:`read`.
open_sweep = read
