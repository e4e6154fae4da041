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
from typing import TYPE_CHECKING

from ..errors import HarmonicError
from ..finite import check_result
from .netcdf import _require, _require_h5py
from .signals import _deliver_pending, _main_thread, _mask, _on_term, _Terminate
from .target import (NO_SPACE, TOO_LARGE, _cause, _check_space, _is_lazy, _suffix, array_bytes, estimate_bytes,
                     largest_file_bytes)
from .writer import COMPLETE, _fsync, _in_process, _run_writer, _WriterCrashed

if TYPE_CHECKING:
    import xarray as xr

    from ..sweep import SweepArrays

__all__ = ['write', 'write_arrays', 'publish', 'publish_file', 'remove_stale', 'host_tag', 'STALE_AGE']

def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


_TAG: list = []


def host_tag() -> str:
    """8 hex digits naming this host, boot and PID namespace: whose process ids a temporary name's pid is.

    A hash of the host name, ``/proc/sys/kernel/random/boot_id`` and the inode
    of ``/proc/self/ns/pid``. A temporary file of another host (NFS), another
    boot or another container carries another tag, and :func:`remove_stale`
    never judges it by a pid that means nothing here.

    Examples
    --------
    >>> len(host_tag()), host_tag() == host_tag()
    (8, True)
    """
    if not _TAG:
        import hashlib
        import socket

        parts = [socket.gethostname()]
        try:
            with open("/proc/sys/kernel/random/boot_id", encoding="ascii") as fh:
                parts.append(fh.read().strip())
        except OSError:
            pass
        try:
            parts.append(str(os.stat("/proc/self/ns/pid").st_ino))
        except OSError:
            pass
        _TAG.append(hashlib.sha1("\0".join(parts).encode()).hexdigest()[:8])
    return _TAG[0]


#: A temporary file of another host, boot or container (or of an untagged older version) is removed only when
#: it has not changed for this long [s]: a write does not take a day.
STALE_AGE = 86400.0


def _temp_name(path: Path, kind: str = "tmp") -> Path:
    """``.<name>.<pid>.<tag>-<hex>.<kind>`` next to ``path`` (:func:`host_tag`)."""
    directory = path.parent if str(path.parent) else Path(".")
    return directory / f".{path.name}.{os.getpid()}.{host_tag()}-{secrets.token_hex(4)}.{kind}"


#: Names of the temporary files and versions this process is writing now (any thread).
_WRITING: set = set()


def _stale(entry, pid: int, tag: str | None) -> bool:
    """Whether a temporary file's writer is gone: by its pid if the tag is ours, else by its age."""
    if tag == host_tag():
        return entry.name not in _WRITING if pid == os.getpid() else not _alive(pid)
    import time

    try:
        return time.time() - entry.stat(follow_symlinks=False).st_mtime > STALE_AGE
    except OSError:
        return False


def remove_stale(path: str | os.PathLike) -> list[Path]:
    """Remove the temporary files of writes to ``path`` whose process is gone; return what was removed.

    Temporary files are named ``.<name>.<pid>.<tag>-<hex>.tmp`` in the target's
    directory (Zarr versions ``... .v``, see :func:`write`), ``tag`` naming the
    host, boot and PID namespace (:func:`host_tag`). One of ours whose process
    no longer exists is a leftover (after a ``SIGKILL`` or a power cut) and is
    deleted by the next write to the same place. One of another host, boot or
    container (or without a tag) is deleted only after :data:`STALE_AGE`
    without a change: its pid cannot be checked from here. A Zarr version that
    ``path`` points to, or the newest other complete one (a reader may still be
    reading it), stays.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> gone = f".out.nc.999999999.{host_tag()}-ab12.tmp"                # our host; a pid that cannot exist
    >>> open(os.path.join(d, gone), "w").close()
    >>> open(os.path.join(d, ".out.nc.999999999.0badc0de-ab12.tmp"), "w").close()    # another host's
    >>> [p.name == gone for p in remove_stale(os.path.join(d, "out.nc"))], os.listdir(d)
    ([True], ['.out.nc.999999999.0badc0de-ab12.tmp'])
    """
    import re

    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    pattern = re.compile(rf"^\.{re.escape(path.name)}\.(\d+)\.(?:([0-9a-f]{{8}})-)?[0-9a-f]+\.(tmp|v|lnk)$")
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    keep = _versions_in_use(path, entries, pattern)
    for entry in entries:
        match = pattern.match(entry.name)
        if match is None or entry.name in keep or not _stale(entry, int(match.group(1)), match.group(2)):
            continue
        if match.group(3) == "v" and _links_to(path, entry.name):
            continue                    # published by a writer that finished after the scan: now in use
        _remove(Path(entry.path))
        if not os.path.lexists(entry.path):
            removed.append(Path(entry.path))
    return removed


def _links_to(path: Path, name: str) -> bool:
    """Whether the store ``path`` is now a symlink to the version ``name``.

    Read again after a version is judged stale and before it is removed: its writer
    has finished by then (a version stays in ``_WRITING``, or its process alive, until
    its write returns, after its publish), so a link read now that does not name it
    cannot come to name it later.
    """
    try:
        return path.is_symlink() and os.path.basename(os.readlink(path)) == name
    except OSError:
        return False


def _versions_in_use(path: Path, entries, pattern) -> set:
    """The Zarr versions to keep: the one ``path`` links to and the newest other complete one."""
    keep = set()
    try:
        if path.is_symlink():
            keep.add(os.path.basename(os.readlink(path)))
    except OSError:
        pass
    complete = []
    for entry in entries:
        match = pattern.match(entry.name)
        if match and match.group(3) == "v" and entry.name not in keep and \
                os.path.exists(os.path.join(entry.path, COMPLETE)):
            try:
                complete.append((os.stat(os.path.join(entry.path, COMPLETE)).st_mtime_ns, entry.name))
            except OSError:
                pass
    if complete:
        keep.add(max(complete)[1])
    return keep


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
    >>> import xarray as xr
    >>> xr.testing.assert_identical(harmonic.io.read(p), ds)
    >>> print(open(write(ds, os.path.join(d, "sweep.csv"))).readline().strip())
    result,variant,tool_mass_kg,excitation,measure,frequency_Hz,quantity,point,point_name,element,element_id,segment,value,units
    """
    import xarray as xr

    if not isinstance(ds, xr.Dataset):
        raise HarmonicError(f"write takes an xarray.Dataset, got {type(ds).__name__}")
    path = Path(path)
    suffix = _suffix(path)
    check_result(ds, what=f"out: {path.name}")      # no inf or stray NaN is ever written
    if suffix == ".csv":
        from .csv import _check_csv

        _check_csv(ds)
    elif suffix == ".zarr":
        _require("zarr", "out: Zarr stores need the zarr package (pip install zarr), or write .nc")
    else:
        _require_h5py()
    return _commit(ds, path, suffix, progress=progress,
                   sizes=lambda: (estimate_bytes(ds, suffix),
                                  largest_file_bytes(ds, suffix) if suffix == ".zarr" else None),
                   in_process=suffix == ".csv" or _is_lazy(ds))


def write_arrays(parts: SweepArrays, path: str | os.PathLike, *, progress: bool = False) -> Path:
    """Write a sweep given as plain arrays (:func:`harmonic.sweep.sweep_arrays`) to a ``.nc`` file, as :func:`write`.

    The same file as ``write(dataset(...), path)`` of its Dataset (the NetCDF
    written by h5netcdf directly, :func:`harmonic.io.netcdf.arrays_to_netcdf`),
    with the same checks, atomic rename and signal handling, but neither
    xarray nor pandas imported. ``parts.finite`` False (a sweep at the edge of
    double precision): the Dataset is built and checked, and :func:`write` writes it.

    Examples
    --------
    >>> import tempfile, os, xarray as xr, harmonic
    >>> from harmonic.sweep import sweep_arrays
    >>> p = write_arrays(sweep_arrays("iso10068-z", [16.0, 90.0]), os.path.join(tempfile.mkdtemp(), "s.nc"))
    >>> xr.testing.assert_identical(harmonic.io.read(p), harmonic.sweep("iso10068-z", [16.0, 90.0]))
    """
    path = Path(path)
    suffix = _suffix(path)
    if suffix != ".nc":
        raise HarmonicError(f"out: write_arrays writes .nc files, got {str(path)!r} (use harmonic.io.write)")
    if not parts.finite:
        from ..sweep import dataset

        return write(dataset(parts.data_vars, parts.coords, parts.attrs), path, progress=progress)
    _require_h5py()
    return _commit(parts, path, suffix, progress=progress, in_process=False,
                   sizes=lambda: (array_bytes(v[1] for v in (*parts.data_vars.values(), *parts.coords.values())),
                                  None))


def _commit(ds, path: Path, suffix: str, *, progress: bool, sizes, in_process: bool) -> Path:
    """The checks of the target and the space, then the serialisation into a temporary file and its rename.

    ``sizes()``: (estimated bytes of the file, of its largest file (Zarr) or None); ``in_process``:
    serialise here instead of in a forked writer.
    """
    directory = path.parent if str(path.parent) else Path(".")
    _check_kind(path, suffix)
    if not directory.is_dir():
        raise HarmonicError(f"out: cannot write {str(path)!r}: directory {str(directory)!r} does not exist")
    remove_stale(path)
    nbytes, largest = sizes()
    _check_space(path, directory, nbytes, nbytes if largest is None else largest)
    bar = _bar(nbytes, path) if progress else None
    old_term = None
    tmp = _temp_name(path, "v" if suffix == ".zarr" else "tmp")
    _WRITING.add(tmp.name)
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
            if in_process or not hasattr(os, "fork"):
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
        if suffix == ".zarr":
            remove_stale(path)          # versions older than the one just replaced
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
        _WRITING.discard(tmp.name)
        if bar is not None:
            bar(None)
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
    return path


def _check_kind(path: Path, suffix: str) -> None:
    """Refuse a target that is not what the suffix says: a directory for a file, a file or device for a store."""
    try:
        st = os.stat(path)                                   # through a symlink: what a write would replace
    except OSError:
        return
    if suffix == ".zarr":
        if not stat.S_ISDIR(st.st_mode):
            raise HarmonicError(f"out: {str(path)!r} exists and is not a Zarr store (a directory): remove it or "
                                "give another name")
        return
    if stat.S_ISDIR(st.st_mode):
        raise HarmonicError(f"out: {str(path)!r} is a directory, give a file name ending in {suffix}")
    if not stat.S_ISREG(st.st_mode):
        raise HarmonicError(f"out: {str(path)!r} is not a regular file (a device, FIFO or socket, or a link to "
                            "one): give a file name")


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


def _publish_store(version: Path, path: Path) -> None:
    """Point the store ``path`` at the complete ``version`` directory by one atomic rename of a symlink.

    ``path`` becomes (or stays) a symlink to the hidden version directory next
    to it; a reader that resolves it (:func:`harmonic.io.read` does) sees one
    version whole. The version gets the permissions of the store it replaces
    (a new one: ``0777`` less the umask). A store that is still a plain
    directory (written before versions) is moved aside first: two renames, once.
    """
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = 0o777 & ~_umask()
    os.chmod(version, mode)
    link = _temp_name(path, "lnk")
    os.symlink(version.name, link)
    try:
        if path.is_dir() and not path.is_symlink():
            trash = _temp_name(path, "tmp")
            os.replace(path, trash)
            os.replace(link, path)
            _remove(trash)
        else:
            os.replace(link, path)
    except BaseException:
        _remove(link)
        raise


def publish(tmp: str | os.PathLike, path: str | os.PathLike) -> Path:
    """Move the finished temporary file ``tmp`` onto ``path`` (atomic), with the mode a new file would get.

    A temporary file is created readable by the owner only (0600); the result
    gets the permissions of any file the user creates (``0666`` less the umask),
    or keeps those of the file it replaces. A directory (a Zarr store version)
    is published by one atomic rename of a symlink ``path`` -> version
    (``_publish_store``); older versions are removed by :func:`remove_stale`.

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
        _publish_store(tmp, path)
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
