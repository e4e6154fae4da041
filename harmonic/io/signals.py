"""SIGINT and SIGTERM during a write: blocked around the rename, deferred while CSV is written, delivered after.

``_mask`` blocks or unblocks both; ``_deliver_pending`` runs the handler of a
signal that came while they were blocked, in the caller's frame; ``_Deferred``
records them while other threads run (polars, BLAS) and raises them at a
checkpoint; a library caller's SIGTERM (default action) becomes ``_Terminate``
so the temporary file is removed before the process dies of it.
"""

from __future__ import annotations

import os
import signal
import threading

__all__ = []

_SIGNALS = {getattr(signal, s) for s in ("SIGINT", "SIGTERM") if hasattr(signal, s)}


def _mask(how) -> None:
    """Block or unblock SIGINT and SIGTERM; unblocking raises a signal that came meanwhile (its handler runs)."""
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(how, _SIGNALS)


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


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class _Terminate(BaseException):
    """SIGTERM during a library caller's write: clean up, then die of SIGTERM as the default would."""


def _on_term(signum, frame):
    raise _Terminate()
