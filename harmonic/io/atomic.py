"""The atomic write: a temporary file next to the target, renamed onto it only when complete.

:func:`write` checks the target and the space first, serialises into
``.<name>.<pid>.<hex>.tmp`` (:mod:`harmonic.io.writer`), renames it onto the
target with SIGINT and SIGTERM blocked (:func:`publish`, :mod:`harmonic.io.signals`)
and fsyncs the directory; on any error or signal no file is left behind and the
old one stays. :func:`remove_stale` removes the leftovers of a killed write.
"""

from __future__ import annotations

import os
import secrets
import signal
import stat
import sys
import tempfile
from pathlib import Path

import xarray as xr
from ..errors import HarmonicError
from .csv import _check_csv
from .netcdf import _require, _require_h5py
from .signals import _deliver_pending, _main_thread, _mask, _on_term, _Terminate
from .target import NO_SPACE, TOO_LARGE, _cause, _check_space, _is_lazy, _suffix, estimate_bytes
from .writer import _fsync, _in_process, _run_writer, _WriterCrashed

__all__ = ['write', 'publish', 'publish_file', 'remove_stale']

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
        message names the path); ``.csv`` for a Dataset with dims beyond those of a
        sweep, responses or respond result, e.g. a study (write ``.nc``); the file does not fit on the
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
    >>> xr.testing.assert_identical(harmonic.io.read(p), ds)
    >>> print(open(write(ds, os.path.join(d, "sweep.csv"))).readline().strip())
    result,variant,tool_mass_kg,excitation,measure,frequency_Hz,quantity,point,point_name,element,element_id,segment,value,units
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


def publish_file(path: str | os.PathLike, fill) -> Path:
    """Make ``path`` atomically: ``fill(tmp)`` writes a temporary file next to it, which then replaces ``path``.

    The temporary file is fsynced and renamed by :func:`publish`; on any error or
    signal in ``fill`` it is removed and ``path`` is left as it was. For the small
    files (model files, reports, figures) written in one piece.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "note.md")
    >>> _ = publish_file(p, lambda tmp: open(tmp, "w").write("# new\\n"))
    >>> open(p).read()
    '# new\\n'
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        fill(tmp)
        _fsync(tmp)
        return publish(tmp, path)
    except BaseException:
        _remove(Path(tmp))
        raise
