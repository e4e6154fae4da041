"""Serialising a Dataset into its temporary file: in a forked writer process (NetCDF, Zarr) or here (CSV, dask).

A crash or a signal inside the HDF5 library ends only the forked writer
(``_run_writer``); CSV (polars' thread pool does not survive a fork), dask-backed
data, or no ``fork``, are serialised in this process (``_in_process``) with the
signals deferred to checkpoints between pieces. Every file is fsync'ed.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path
from typing import TYPE_CHECKING

from .netcdf import encode, arrays_to_netcdf
from .signals import _Deferred, _main_thread, _mask

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["COMPLETE"]

#: The file a Zarr store of :func:`harmonic.io.write` gets last, after every array is written and fsync'ed:
#: :func:`harmonic.io.read` refuses a store without it (a write that was interrupted or failed).
COMPLETE = ".harmonic-complete"

def _fsync(path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError:                       # pragma: no cover - some file systems refuse a directory fsync
        pass
    finally:
        os.close(fd)


def _write_csv(ds, handle, bar=None, checkpoint=None) -> None:
    """:func:`harmonic.io.csv._write_csv`, imported when a CSV is written (it imports xarray)."""
    from .csv import _write_csv as write

    write(ds, handle, bar, checkpoint)


def _serialise(ds: xr.Dataset, suffix: str, tmp: Path, bar=None, checkpoint=None) -> None:
    """Write ``ds`` to the temporary ``tmp`` in the format of ``suffix``, then fsync it.

    ``ds`` may also be a :class:`harmonic.sweep.SweepArrays` (``.nc`` only: :func:`arrays_to_netcdf`).
    ``bar`` (CSV progress) and ``checkpoint`` (CSV: delivers a pending signal) are called after each piece.
    """
    if not hasattr(ds, "to_netcdf"):      # plain arrays (harmonic.sweep.SweepArrays), NetCDF: h5netcdf itself
        arrays_to_netcdf(ds.data_vars, ds.coords, ds.attrs, tmp)
        _fsync(tmp)
        return
    if suffix == ".csv":
        with open(tmp, "wb") as handle:
            _write_csv(ds, handle, bar, checkpoint)
            handle.flush()
            os.fsync(handle.fileno())
        return
    if suffix == ".zarr":
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")                  # zarr's notes on v2 and consolidated metadata
            encode(ds).to_zarr(tmp, mode="w", zarr_format=2, consolidated=True)   # v2: a stable spec for strings
        for root, dirs, files in os.walk(tmp):
            for name in files:
                _fsync(os.path.join(root, name))
            for name in dirs:
                _fsync(os.path.join(root, name))
        marker = os.path.join(tmp, COMPLETE)                 # last: the store is whole
        with open(marker, "w", encoding="ascii") as fh:
            fh.write("complete\n")
            fh.flush()
            os.fsync(fh.fileno())
        _fsync(tmp)
        return
    encode(ds).to_netcdf(tmp, engine="h5netcdf")
    _fsync(tmp)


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
