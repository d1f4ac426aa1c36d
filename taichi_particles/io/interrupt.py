"""Ctrl-C and SIGTERM as an exception, so a stopped run still closes its outputs.

    with interruptible():
        with open_writer(path, static) as traj:   # closed with the frames so far
            ...                                   # Interrupted raised here on a signal

`Interrupted` is a BaseException (like KeyboardInterrupt), so ``except
Exception`` blocks do not swallow it; the CLI exits with its `status`.

`shielded()` holds SIGINT / SIGTERM back while a unit of work must not be cut
in two (a frame handed to ffmpeg, an HDF5 write), then handles them as the
handler in place before would have: Interrupted, KeyboardInterrupt, or the
default termination. Python runs signal handlers only in the main thread, so
work in other threads is never cut by one and needs no shield.
"""
from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """The run was stopped by a signal. `status` is the exit status a shell
    expects: 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""

    def __init__(self, signum: int):
        self.signum = int(signum)
        self.signal_name = signal.Signals(self.signum).name
        """e.g. "SIGTERM" """
        self.status = 128 + self.signum
        """exit status: 130 for SIGINT, 143 for SIGTERM"""
        super().__init__(f"interrupted by {self.signal_name}")


def _raise_interrupted(signum, _frame):
    raise Interrupted(signum)


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _install(handlers: dict) -> None:
    for s, h in handlers.items():
        signal.signal(s, signal.SIG_DFL if h is None else h)


@contextmanager
def interruptible():
    """While active, SIGINT and SIGTERM raise Interrupted in the main thread.

    The previous handlers are restored on exit. Outside the main thread (where
    Python cannot install signal handlers) this does nothing.
    """
    if not _in_main_thread():
        yield
        return
    previous = {s: signal.signal(s, _raise_interrupted) for s in SIGNALS}
    try:
        yield
    finally:
        _install(previous)


def _deliver(handler, signum: int) -> None:
    """Handle a held signal as `handler` (already back in place) would have."""
    if callable(handler):
        handler(signum, None)  # e.g. raises Interrupted or KeyboardInterrupt
    elif handler in (None, signal.SIG_DFL):
        os.kill(os.getpid(), signum)  # the default action: terminate
    # SIG_IGN: nothing


@contextmanager
def shielded(strict: bool = False):
    """Hold SIGINT / SIGTERM until the block ends, then handle the first one held.

    Not strict: a second signal during the block is handled at once, a way out
    of a block that hangs (e.g. a stuck ffmpeg). Strict: every signal waits;
    for C libraries that call back into Python (h5py's file-object driver),
    where an exception must never be raised. A no-op outside the main thread.
    """
    if not _in_main_thread():
        yield
        return
    held: list[int] = []
    previous: dict = {}

    def hold(signum, _frame):
        if held and not strict:
            _install(previous)
            held.clear()
            _deliver(previous[signum], signum)
        elif not held:
            held.append(signum)

    previous.update({s: signal.signal(s, hold) for s in SIGNALS})
    try:
        yield
    finally:
        _install(previous)
        if held:
            _deliver(previous[held[0]], held[0])
