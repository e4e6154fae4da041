"""Signals in a ``harmonic`` command: SIGINT and SIGTERM stop the work; a complete output holds them.

:func:`harmonic.cli.main` installs :func:`on_signal` for SIGINT and SIGTERM, so
either raises :class:`Interrupted` in the main thread; the command's temporary
files are removed and the old output stays. Once a command's output file is in
place it calls :func:`hold_signals`: a signal arriving after that waits until the
process ends (or until ``main`` returns, called in process).

Examples
--------
>>> import signal
>>> status(Interrupted(signal.SIGTERM))
(143, 'SIGTERM')
"""

from __future__ import annotations

__all__ = ["Interrupted", "on_signal", "status", "hold_signals", "release_signals", "is_main_thread"]


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM in a command: the work stops, temporary files are removed, the old output stays."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def on_signal(signum, frame):
    """The handler of SIGINT and SIGTERM: raise :class:`Interrupted`."""
    raise Interrupted(signum)


def status(e: KeyboardInterrupt) -> tuple[int, str]:
    """Exit status after a signal: 128 + its number (SIGINT 130, SIGTERM 143), as a shell reports it; its name."""
    import signal

    signum = getattr(e, "signum", signal.SIGINT)
    return 128 + int(signum), signal.Signals(signum).name


_HELD = []


def hold_signals() -> None:
    """Block SIGINT and SIGTERM for the rest of the command (its output is complete; see :func:`harmonic.cli.main`)."""
    import signal

    if hasattr(signal, "pthread_sigmask") and not _HELD:
        _HELD.append(signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM}))


def release_signals() -> None:
    """Restore the signal mask of before :func:`hold_signals` (if it held them)."""
    import signal

    if _HELD:
        signal.pthread_sigmask(signal.SIG_SETMASK, _HELD.pop())


def is_main_thread() -> bool:
    """Whether this is the main thread (only it can install signal handlers)."""
    import threading

    return threading.current_thread() is threading.main_thread()
