"""Reading a user's input file (an excitation, a band table) as text: a regular file, of a bounded size, UTF-8.

:func:`read_text` refuses in one line, naming the option and the file, what would
otherwise hang (a FIFO), read for ever (a device), say "not found" (a directory)
or end in a traceback (bytes that are not UTF-8); :func:`short` is how an
offending value of a file is echoed: truncated, so that a file given by mistake
(a key, a password) is never printed whole.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import HarmonicError
from ..limits import format_bytes

__all__ = ["read_text", "short", "INPUT_BYTES"]

#: Largest input text file read [bytes]: an excitation or band table is a few kB (10,000 bands about 0.5 MB).
INPUT_BYTES = 2 << 20


def short(value, width: int = 24) -> str:
    """``repr(value)``, cut to about ``width`` characters with ``...``.

    Examples
    --------
    >>> short("f_lo,f_hi,psd")
    "'f_lo,f_hi,psd'"
    >>> short("password=hunter2 and the rest of the line", 12)
    "'password=hu...'"
    """
    text = str(value)
    return repr(text) if len(text) <= width else repr(text[:width - 1]) [:-1] + "...'"


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_text(path: str | os.PathLike, *, option: str, max_bytes: int = INPUT_BYTES) -> str:
    """The text of the input file ``path`` given with ``option``; one-line HarmonicError otherwise.

    Refused: a missing file; a directory, FIFO, device or socket; a file over
    ``max_bytes``; bytes that are not UTF-8 (the message gives the offset, not the bytes).

    Examples
    --------
    >>> import tempfile
    >>> read_text(tempfile.mkdtemp(), option="--excitation")      # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: --excitation: '...' is a directory, not a file
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise HarmonicError(f"{option}: file {str(path)!r} not found") from None
    except OSError as e:
        raise HarmonicError(f"{option}: cannot read {str(path)!r}: {e.strerror or e}") from None
    if not stat.S_ISREG(st.st_mode):
        raise HarmonicError(f"{option}: {str(path)!r} is {_kind(st.st_mode)}, not a file")
    if st.st_size > max_bytes:
        raise HarmonicError(f"{option}: {str(path)!r} is {format_bytes(st.st_size)}, over the "
                            f"{format_bytes(max_bytes)} an input file may have")
    try:
        with open(path, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as e:
        raise HarmonicError(f"{option}: cannot read {str(path)!r}: {e.strerror or e}") from None
    if len(data) > max_bytes:
        raise HarmonicError(f"{option}: {str(path)!r} is over the {format_bytes(max_bytes)} an input file may have")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise HarmonicError(f"{option}: {str(path)!r} is not UTF-8 text (byte {e.start} on line {line})") from None
