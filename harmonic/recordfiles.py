"""Readers of recordings: CSV/TSV (polars), WAV (scipy.io.wavfile, memory-mapped), NetCDF/zarr (xarray).

:func:`read` is :meth:`harmonic.Recording.read`. A file whose samples as
float64 fit in ``memory`` bytes is read (in pieces) into a :class:`Recording`
held in memory, every check done then. A larger one stays on disk: the returned
Recording carries a source object that yields pieces of :data:`PIECE` samples
per axis on every pass (WAV: slices of a read-only memory map; CSV: the file
parsed again by polars in blocks of whole lines, one piece ahead in a
background thread while the consumer works on the last one; NetCDF/zarr: lazy
slices), each checked as it is read (a gap, an uneven time step), so an error in
the body of a large CSV is raised when a pass reaches it. Opening a large CSV
reads its header and first rows only (the rate); its length is learnt by the
first complete pass, or counted when asked before one. WAV clipping is checked
when the file is opened, in pieces of the map.

Every error is one line naming the file and the column, channel or value.

Examples
--------
>>> import tempfile, os, numpy as np
>>> p = os.path.join(tempfile.mkdtemp(), "r.tsv")
>>> _ = open(p, "w").write("t\\tx\\n0\\t1\\n0.001\\t2\\n0.002\\t2\\n0.0035\\t3\\n0.0045\\t1\\n")
>>> from harmonic.recording import Recording
>>> read(Recording, p)
Traceback (most recent call last):
...
harmonic.errors.HarmonicError: r.tsv: uneven sampling: column 't' steps 0.0015 s at row 3 (t = 0.0035 s), the usual (median) step is 0.001 s
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from .errors import HarmonicError
from .samples import PIECE, UNITS, check_axes, check_gaps

__all__ = ["read", "TIME_NAMES", "STEP_TOLERANCE", "CLIP_RUN"]

#: A time column is named ``t`` or ``time``, optionally followed by a unit (``time_s``, ``t [s]``, ``time(s)``).
TIME_NAMES = re.compile(r"^(t|time)([\s_\[(].*)?$", re.IGNORECASE)
#: Largest departure of a time step from the median step, relative.
STEP_TOLERANCE = 0.01
#: Consecutive samples at the integer full scale of a WAV that count as clipping.
CLIP_RUN = 2
#: Rows whose median time step is the usual step of a CSV's time column.
_HEAD = 65537


def _where(path: Path) -> str:
    return path.name


def _units(units, where: str, default="m/s^2") -> str:
    u = default if units is None else units
    if u not in UNITS:
        raise HarmonicError(f"{where}: units must be one of {', '.join(UNITS)}, got {u!r}")
    return u


def _scale(scale, where: str, default=1.0) -> float:
    if scale is None:
        return default
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise HarmonicError(f"{where}: scale must be a number, got {scale!r}") from None
    if not (np.isfinite(s) and s > 0):
        raise HarmonicError(f"{where}: scale must be > 0 and finite, got {scale!r}")
    return s


def read(cls, path, *, rate=None, columns=None, units=None, scale=None, memory=None, allow_clipped=False):
    """The :class:`Recording` of a file (see :meth:`Recording.read`)."""
    from .samples import MEMORY

    memory = MEMORY if memory is None else memory
    path = Path(path)
    where = _where(path)
    if not path.exists():
        raise HarmonicError(f"{path}: no such file")
    if rate is not None:
        if isinstance(rate, (bool, str)) or not isinstance(rate, (int, float, np.integer, np.floating)) \
                or not (np.isfinite(rate) and rate > 0):
            raise HarmonicError(f"{where}: rate must be > 0 and finite Hz, got {rate!r}")
        rate = float(rate)
    suffix = path.suffix.lower()
    if suffix in (".csv", ".tsv", ".tab", ".txt"):
        return _csv(cls, path, rate, columns, _units(units, where), _scale(scale, where), memory)
    if suffix == ".wav":
        return _wav(cls, path, rate, columns, _units(units, where), scale, memory, allow_clipped)
    if suffix in (".nc", ".zarr", ".h5", ".nc4"):
        return _netcdf(cls, path, rate, columns, units, _scale(scale, where), memory)
    raise HarmonicError(f"{path}: unknown recording format {suffix or '(no suffix)'!r}; give .csv, .tsv, .wav, "
                        ".nc or .zarr")


# --------------------------------------------------------------------------------------------------- CSV / TSV
def _count_rows(path: Path) -> int:
    """Data rows of a text file with a header: newlines counted by numpy in 16 MiB blocks (blank last lines ignored).

    One read of the file into one reused buffer (about 0.15 s for 400 MB from the page cache).
    """
    n, last = 0, 10
    buf = np.empty(1 << 24, dtype=np.uint8)
    with open(path, "rb", buffering=0) as fh:
        while True:
            k = fh.readinto(memoryview(buf))
            if not k:
                break
            n += int(np.count_nonzero(buf[:k] == 10))
            last = int(buf[k - 1])
    lines = n + (0 if last == 10 else 1)                # the header included
    with open(path, "rb") as fh:                          # blank lines at the end
        fh.seek(0, os.SEEK_END)
        fh.seek(max(0, fh.tell() - 4096))
        tail = fh.read()
    trail = tail[len(tail.rstrip(b"\r\n")):].count(b"\n")
    return lines - max(0, trail - 1) - 1


def _text_blocks(fh, step: int):
    """Blocks of whole lines of about ``step`` bytes from the open binary file ``fh``, from its position on.

    The end of each block is found first in a small window of the file before
    ``step`` bytes on (its last newline), then exactly the block is read: one
    read per block, no cut and no carried remainder (no copy of the text). A
    line longer than the block ends it. Blank lines at the end are left out.
    """
    start = fh.tell()
    end = os.fstat(fh.fileno()).st_size
    while end > start:                                      # blank lines and spaces at the end are not rows
        fh.seek(max(start, end - 4096))
        tail = fh.read(end - max(start, end - 4096))
        kept = len(tail.rstrip(b" \t\r\n"))
        end -= len(tail) - kept
        if kept:
            break
    window = 1 << 16
    while start < end:
        stop = min(end, start + max(step, window))
        if stop < end:                                      # end the block after the last newline before stop
            w = window
            while True:
                fh.seek(max(start, stop - w))
                cut = fh.read(stop - max(start, stop - w)).rfind(b"\n")
                if cut >= 0:
                    stop = max(start, stop - w) + cut + 1
                    break
                if stop - w <= start:                       # a line longer than the block: to its end
                    stop = _line_end(fh, stop, end, window)
                    break
                w *= 4
        fh.seek(start)
        block = fh.read(stop - start)
        start = stop
        yield block


def _line_end(fh, pos: int, end: int, window: int) -> int:
    """Offset after the first newline at or after ``pos`` (``end`` if none before it)."""
    while pos < end:
        fh.seek(pos)
        chunk = fh.read(min(window, end - pos))
        i = chunk.find(b"\n")
        if i >= 0:
            return pos + i + 1
        pos += len(chunk)
    return end


def _ahead(items):
    """Iterate ``items`` (an iterator) in a background thread, one item ahead; its exceptions re-raised here.

    The reader (polars' parser, numpy's checks) and the consumer (the compiled
    filter) release the GIL, so the next piece is parsed while this one is
    filtered. At most three items exist at a time: the one in use, one ready and
    one in the making. Leaving the loop early stops the thread at its next item.
    """
    import queue
    import threading

    q: queue.Queue = queue.Queue(maxsize=1)
    stop = threading.Event()

    def put(entry) -> bool:
        while not stop.is_set():
            try:
                q.put(entry, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def work():
        try:
            for item in items:
                if not put((1, item)):
                    return
            put((0, None))
        except BaseException as e:  # noqa: BLE001 - handed to the consumer, raised there
            put((2, e))
        finally:
            close = getattr(items, "close", None)
            if close is not None:
                close()

    thread = threading.Thread(target=work, name="harmonic-csv-reader", daemon=True)
    thread.start()
    try:
        while True:
            kind, item = q.get()
            if kind == 1:
                yield item
            elif kind == 0:
                return
            else:
                raise item
    finally:
        stop.set()


class _Csv:
    """A CSV/TSV on disk: pieces parsed by polars from blocks of whole lines, each checked (gaps, time steps).

    Its length (``shape[1]``, data rows) is learnt by the first complete pass, or
    counted when asked before one (:func:`_count_rows`: one more read of the file).
    """

    def __init__(self, path: Path, sep: str, time: str | None, axes: list[str], n: int | None, rate: float,
                 scale: float, names: list[str] | None = None):
        import threading

        self.path, self.sep, self.time, self.columns = path, sep, time, axes
        self.names = names if names is not None else ([time] if time else []) + list(axes)
        self.rate, self.scale = rate, scale
        self.dt = None                               # median step of the time column (set by the first piece)
        self._n, self._lock, self._row_bytes = n, threading.Lock(), None

    @property
    def n_axes(self) -> int:
        return len(self.columns)

    @property
    def shape(self) -> tuple[int, int]:
        """(axis, rows); the rows counted now if no pass has completed yet."""
        with self._lock:
            if self._n is None:
                self._n = _count_rows(self.path)
        return (len(self.columns), self._n)

    def row_bytes(self) -> float:
        """Mean bytes per row of the first MiB of data (sizes the blocks of text)."""
        if self._row_bytes is None:
            with open(self.path, "rb") as fh:
                fh.readline()
                head = fh.read(1 << 20)
            self._row_bytes = len(head) / max(1, head.count(b"\n"))
        return self._row_bytes

    def parse(self, text: bytes):
        """``(time (m,) or None, values (axis, m))`` float64 of a block of whole lines (no header), by polars.

        Columns are taken by position (schema named ``c0``, ``c1``, ...; the
        others are left as text and not parsed) and stacked once into (axis, m).
        """
        import polars as pl

        cols = ([self.time] if self.time else []) + self.columns
        idx = [self.names.index(c) for c in cols]
        schema = {f"c{i}": pl.Float64 if i in idx else pl.String for i in range(len(self.names))}
        try:
            df = pl.read_csv(text, separator=self.sep, has_header=False, columns=sorted(set(idx)), schema=schema)
        except pl.exceptions.PolarsError as e:
            msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            msg = re.sub(r"'c(\d+)'", lambda m: repr(self.names[int(m.group(1))]), msg)    # the file's names
            raise HarmonicError(f"{_where(self.path)}: cannot read the values ({msg})") from None
        t = df[f"c{idx[0]}"].to_numpy() if self.time else None
        x = np.stack([df[f"c{i}"].to_numpy() for i in idx[1 if self.time else 0:]])
        return t, x

    def frames(self, size: int):
        """``(time, values (axis, m))`` blocks of about ``size`` rows (see :meth:`parse`), in file order.

        The text is read in blocks of about ``size`` rows' worth of bytes cut at a
        newline; only one block of text and its values are held at a time
        (polars' streaming engine reads its batches ahead without bound: 380 MB
        above the imports for a 393 MB CSV).
        """
        step = max(1 << 16, int(0.97 * size * self.row_bytes()))       # a little under a piece of text
        with open(self.path, "rb") as fh:
            fh.readline()                                   # the header (the columns are known by position)
            for text in _text_blocks(fh, step):
                yield self.parse(text)

    def read_all(self):
        """``(time (n,) or None, values (axis, n))`` float64 in one multithreaded polars read.

        Each column is taken as it is (no interleaving copy) and the axes stacked once.
        """
        import polars as pl

        cols = ([self.time] if self.time else []) + self.columns
        try:
            df = pl.read_csv(self.path, separator=self.sep, columns=cols,
                             schema_overrides={c: pl.Float64 for c in cols}, infer_schema=False)
        except pl.exceptions.PolarsError as e:
            msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise HarmonicError(f"{_where(self.path)}: cannot read the values ({msg})") from None
        t = df[self.time].to_numpy() if self.time else None
        return t, np.stack([df[c].to_numpy() for c in self.columns])

    def pieces(self, size: int):
        """(axis, m) float64 pieces (scaled), checked, in time order: read and checked one piece ahead
        in a background thread (:func:`_ahead`)."""
        return _ahead(self._checked(size))

    def _checked(self, size: int):
        start, t_prev = 0, None
        where = _where(self.path)
        for t, x in self.frames(size):
            m = x.shape[1]
            if m == 0:
                continue
            if self.time:
                self.check_time(t, t_prev, start, where)
                t_prev = t[-1]
            check_gaps(x, self.columns, self.rate, start, where)
            for j in range(0, m, size):
                p = x[:, j:j + size] if m > size else x
                yield p * self.scale if self.scale != 1.0 else p
            start += m
        with self._lock:                                   # a complete pass: the length is known
            if self._n is None:
                self._n = start

    def tail(self, m: int) -> np.ndarray:
        """The last ``m`` rows (axis, <= m: all of them in a shorter file), scaled: parsed from the end of the file."""
        size = self.path.stat().st_size
        take = min(size, int(2 * m * self.row_bytes()) + 65536)
        while True:
            with open(self.path, "rb") as fh:
                fh.seek(size - take)
                block = fh.read()
            lines = block.rstrip(b"\r\n").split(b"\n")
            lines = lines[1:]                                  # a partial first line, or the header
            if len(lines) >= m or take >= size:
                break
            take = min(size, 2 * take)
        _, x = self.parse(b"\n".join(lines[-m:]) + b"\n")
        if not np.isfinite(x).all():                       # named by its sample: the length needed only then
            check_gaps(x, self.columns, self.rate, self.shape[1] - x.shape[1], _where(self.path))
        return x * self.scale

    def check_time(self, t, t_prev, start: int, where: str) -> None:
        col = self.time
        tt = t if t_prev is None else np.concatenate([[t_prev], t])
        if self.dt is None:
            if t.size < 2:
                raise HarmonicError(f"{where}: needs at least 2 rows, got {t.size}")
            head = t[:_HEAD]
            if not np.all(np.isfinite(head)):
                i = int(np.flatnonzero(~np.isfinite(head))[0])
                raise HarmonicError(f"{where}: column {col!r} has a gap (empty or NaN) at row {start + i}")
            self.dt = float(np.median(np.diff(head)))         # the usual step, from the first rows
            if not self.dt > 0:
                raise HarmonicError(f"{where}: column {col!r} must increase, got {t[0]:g} then {t[-1]:g} s")
        dev = np.diff(tt)                                  # in place: the step's departure from the usual one
        dev -= self.dt
        np.abs(dev, out=dev)
        if not dev.max() <= STEP_TOLERANCE * self.dt:      # NaN too
            if not np.all(np.isfinite(t)):
                i = int(np.flatnonzero(~np.isfinite(t))[0])
                raise HarmonicError(f"{where}: column {col!r} has a gap (empty or NaN) at row {start + i}")
            steps = np.diff(tt)
            i = int(np.flatnonzero(np.abs(steps - self.dt) > STEP_TOLERANCE * self.dt)[0])
            row = start + i + (0 if t_prev is not None else 1)
            raise HarmonicError(f"{where}: uneven sampling: column {col!r} steps {steps[i]:.6g} s at row {row} "
                                f"(t = {tt[i + 1]:.6g} s), the usual (median) step is {self.dt:.6g} s")


def _csv(cls, path: Path, rate, columns, units, scale, memory):
    where = _where(path)
    with open(path, "rb") as fh:
        head = fh.readline().decode("utf-8", errors="replace").rstrip("\r\n")
    sep = "\t" if path.suffix.lower() in (".tsv", ".tab") or ("\t" in head and "," not in head) else ","
    names = [c.strip() for c in head.split(sep)]
    if not head or len(names) < 1:
        raise HarmonicError(f"{where}: the first line must name the columns (time and axes), got {head!r}")
    times = [c for c in names if TIME_NAMES.match(c)]
    time = times[0] if times else None
    if columns is not None:
        columns = [columns] if isinstance(columns, str) else list(columns)
        for c in columns:
            if c not in names:
                raise HarmonicError(f"{where}: no column {c!r} (columns: {', '.join(names)})")
        axes = columns
    else:
        xyz = [c for c in names if c.lower() in ("x", "y", "z")]
        axes = xyz or [c for c in names if c != time]
    if not axes:
        raise HarmonicError(f"{where}: no axis column (columns: {', '.join(names)})")
    if time is None and rate is None:
        raise HarmonicError(f"{where}: no time column ('t' or 'time') and no rate given (rate=...)")
    if rate is not None:
        time = None                                        # a given rate: the time column is not used
    if path.stat().st_size <= memory:                      # in memory: one multithreaded read, then the checks
        src = _Csv(path, sep, time, axes, 0, rate if rate is not None else 1.0, scale, names)
        t, out = src.read_all()                              # gaps: checked by the Recording
        n = out.shape[1]
        if n < 2:
            raise HarmonicError(f"{where}: needs at least 2 rows of samples, got {n}")
        if time is not None:
            src.check_time(t, None, 0, where)
            src.rate = (n - 1) / (t[-1] - t[0])
        if scale != 1.0:
            out *= scale
        out.setflags(write=False)                          # ours alone: the Recording keeps it without a copy
        return cls(out, src.rate, axes=tuple(axes), units=units, name=path.name)
    src = _Csv(path, sep, time, axes, None, rate if rate is not None else 1.0, scale, names)
    t, x = next(src.frames(_HEAD), (None, np.zeros((len(axes), 0))))   # the first rows (the length: by a pass)
    if x.shape[1] < 2:
        raise HarmonicError(f"{where}: needs at least 2 rows of samples, got {x.shape[1]}")
    if time is not None:                                   # the rate from the first rows' time steps
        if t.size < 2 or not np.all(np.isfinite(t[:2])):
            raise HarmonicError(f"{where}: column {time!r} needs at least 2 finite times")
        src.check_time(t, None, 0, where)
        src.rate = 1.0 / src.dt
    return cls(None, src.rate, axes=tuple(axes), units=units, name=path.name, source=src)


class _Pieces:
    """A source of samples (axis, time) read by ``slice(i, j)``: in pieces, or its last ``m`` samples."""

    shape: tuple[int, int]

    @property
    def n_axes(self) -> int:
        return self.shape[0]

    def slice(self, i: int, j: int) -> np.ndarray:  # pragma: no cover (each source has its own)
        raise NotImplementedError

    def pieces(self, size: int):
        for i in range(0, self.shape[1], size):
            yield self.slice(i, i + size)

    def tail(self, m: int) -> np.ndarray:
        return self.slice(max(0, self.shape[1] - m), self.shape[1])


# --------------------------------------------------------------------------------------------------------- WAV
class _Wav(_Pieces):
    """A WAV's PCM data, memory-mapped read-only: (time, channel) -> scaled float64 pieces (axis, m)."""

    def __init__(self, data, scale: float, path: Path):
        self.data, self.scale, self.path = data, scale, path
        self.shape = (data.shape[1], data.shape[0])

    def slice(self, i: int, j: int) -> np.ndarray:
        return np.asarray(self.data[i:j], dtype=float).T * self.scale


def _check_clipping(data, path: Path, axes, rate: float) -> None:
    """One-line error at the first run of CLIP_RUN samples at the integer full scale of any channel."""
    info = np.iinfo(data.dtype)
    first, count = None, 0
    step = PIECE
    for i in range(0, data.shape[0], step):
        x = data[max(0, i - CLIP_RUN + 1):i + step]
        full = (x == info.max) | (x == info.min)
        run = full[CLIP_RUN - 1:].copy()
        for j in range(1, CLIP_RUN):
            run &= full[CLIP_RUN - 1 - j:full.shape[0] - j]
        if run.any():
            count += int(run.sum())
            if first is None:
                r, c = np.nonzero(run)
                k = int(np.argmin(r))
                first = (int(r[k]) + max(0, i - CLIP_RUN + 1), int(c[k]))
    if first is not None:
        n, ch = first
        raise HarmonicError(f"{path.name}: channel {axes[ch]!r} is clipped: {count} runs of {CLIP_RUN} samples at "
                            f"the integer full scale ({info.min}/{info.max}), first at sample {n} (t = {n / rate:g} s); "
                            "allow_clipped=True accepts it")


def _wav(cls, path: Path, rate, columns, units, scale, memory, allow_clipped):
    import scipy.io.wavfile as wavfile

    where = _where(path)
    try:
        try:
            fs, data = wavfile.read(path, mmap=True)
        except ValueError:                                  # 24-bit PCM cannot be mapped
            fs, data = wavfile.read(path)
    except (ValueError, OSError, EOFError) as e:
        raise HarmonicError(f"{where}: not a readable WAV file ({str(e).splitlines()[0] if str(e) else e!r})") \
            from None
    if data.ndim == 1:
        data = data[:, None]
    integer = np.issubdtype(data.dtype, np.integer)
    if integer and scale is None:
        raise HarmonicError(f"{where}: integer PCM needs the calibration scale (scale=, m/s^2 per count)")
    s = _scale(scale, where)
    if rate is not None and abs(rate - fs) > 1e-9 * fs:
        raise HarmonicError(f"{where}: rate {rate:g} Hz differs from the file's {fs} Hz")
    axes = columns if columns is None or not isinstance(columns, str) else [columns]
    axes = check_axes(axes, data.shape[1], where)
    if data.shape[0] < 2:
        raise HarmonicError(f"{where}: needs at least 2 samples, got {data.shape[0]}")
    if integer and not allow_clipped:
        _check_clipping(data, path, axes, float(fs))
    src = _Wav(data, s, path)
    if not integer:
        for i, p in enumerate(src.pieces(PIECE)):
            check_gaps(p, axes, float(fs), i * PIECE, where)
    if 8.0 * data.shape[0] * data.shape[1] > memory:
        return cls(None, float(fs), axes=axes, units=units, name=path.name, source=src)
    return cls(np.concatenate(list(src.pieces(PIECE)), axis=1), float(fs), axes=axes, units=units, name=path.name)


# -------------------------------------------------------------------------------------------------- NetCDF/zarr
class _Array(_Pieces):
    """A lazy DataArray (axis, time): scaled float64 pieces, checked for gaps."""

    def __init__(self, da, scale: float, axes, rate: float, path: Path):
        self.da, self.scale, self.axes, self.rate, self.path = da, scale, axes, rate, path
        self.shape = (da.shape[0], da.shape[1])

    def slice(self, i: int, j: int) -> np.ndarray:
        x = np.asarray(self.da.isel(time=slice(i, j)).values, dtype=float) * self.scale
        check_gaps(x, self.axes, self.rate, i, _where(self.path))
        return x


def _netcdf(cls, path: Path, rate, columns, units, scale, memory):
    import xarray as xr

    where = _where(path)
    try:
        ds = xr.open_zarr(path) if path.suffix.lower() == ".zarr" else xr.open_dataset(path)
    except Exception as e:  # noqa: BLE001 - any reader failure is a bad file
        raise HarmonicError(f"{where}: not a readable NetCDF/zarr file ({str(e).splitlines()[0] if str(e) else e!r})") \
            from None
    names = list(ds.data_vars)
    if columns is not None:
        name = columns if isinstance(columns, str) else (list(columns) + [None])[0]
        if name not in names:
            raise HarmonicError(f"{where}: no variable {name!r} (variables: {', '.join(names)})")
    elif "acceleration" in names:
        name = "acceleration"
    elif len(names) == 1:
        name = names[0]
    else:
        raise HarmonicError(f"{where}: {len(names)} variables; choose one with columns= ({', '.join(names)})")
    da = ds[name]
    if "time" not in da.dims or da.ndim > 2:
        raise HarmonicError(f"{where}: variable {name!r} must have a 'time' dimension and at most one other, "
                            f"got dims {da.dims}")
    if da.ndim == 1:
        da = da.expand_dims("axis")
    other = [d for d in da.dims if d != "time"][0]
    da = da.transpose(other, "time")
    labels = [str(v) for v in da[other].values] if other in da.coords else None
    axes = check_axes(labels, da.shape[0], where)
    n = da.shape[1]
    if n < 2:
        raise HarmonicError(f"{where}: needs at least 2 samples, got {n}")
    u = _units(units if units is not None else da.attrs.get("units"), where)
    if "time" in da.coords:
        fs = None
        t = da["time"]
        dt = float(t[-1] - t[0]) / (n - 1)
        for i in range(0, n, PIECE):
            tt = np.asarray(t.isel(time=slice(max(0, i - 1), i + PIECE)).values, dtype=float)
            steps = np.diff(tt)
            bad = ~(np.abs(steps - dt) <= STEP_TOLERANCE * dt)
            if bad.any():
                j = int(np.flatnonzero(bad)[0])
                raise HarmonicError(f"{where}: uneven sampling: 'time' steps {steps[j]:.6g} s at sample "
                                    f"{max(0, i - 1) + j + 1}, the mean step is {dt:.6g} s")
        fs = 1.0 / dt
        if rate is not None and abs(rate - fs) > STEP_TOLERANCE * fs:
            raise HarmonicError(f"{where}: rate {rate:g} Hz differs from the time coordinate's {fs:g} Hz")
    elif rate is not None:
        fs = rate
    elif "sampling_rate" in da.attrs:
        fs = float(da.attrs["sampling_rate"])
    else:
        raise HarmonicError(f"{where}: no 'time' coordinate and no rate given (rate=...)")
    src = _Array(da, scale, axes, fs, path)
    if 8.0 * n * da.shape[0] > memory:
        return cls(None, fs, axes=axes, units=u, name=path.name, source=src)
    return cls(np.concatenate(list(src.pieces(PIECE)), axis=1), fs, axes=axes, units=u, name=path.name)
