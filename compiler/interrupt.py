"""Cooperative Ctrl-C: the first interrupt asks the running solve to stop and report its best route.

``solve`` runs a backend inside ``interruptible()``. The first SIGINT only sets a flag; backends
poll ``stop_requested()`` between their own steps (MIP re-solves, search callbacks, annealing
batches) and return their incumbent as FEASIBLE, or UNKNOWN with none. A second SIGINT raises
KeyboardInterrupt as usual, for a backend stuck in native code.

Scopes nest: a batch of solves runs inside one ``interruptible()`` of its own, so a Ctrl-C that
lands between two solves (writing a row, verifying) is recorded in the batch's scope instead of
raising KeyboardInterrupt wherever the main thread happens to be — where a finalizer or a
library's ``except BaseException`` could swallow it. What a scope saw is in the ``Interruption``
it yields, filled by the handler itself and read after the handler is restored, so no signal falls
between a read of the flag and the restore.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass

_requested = threading.Event()
_scopes: list[Interruption] = []  # the open scopes of the main thread, outermost first


@dataclass
class Interruption:
    """What happened inside one ``interruptible()`` scope."""

    signalled: bool = False  # a Ctrl-C arrived while the scope was open
    stopped: bool = False  # a stop was requested (Ctrl-C, a watchdog, request_stop); set at exit


def stop_requested() -> bool:
    """True once the user pressed Ctrl-C (or embedding code asked) during the current solve."""
    return _requested.is_set()


def request_stop() -> None:
    """What the first Ctrl-C does; also callable from tests, watchdogs and embedding code."""
    _requested.set()


def _handler(signum, frame) -> None:
    if _requested.is_set() and any(s.signalled for s in _scopes):
        raise KeyboardInterrupt
    for scope in _scopes:
        scope.signalled = True
    _requested.set()


@contextlib.contextmanager
def interruptible() -> Iterator[Interruption]:
    """A scope in which the first Ctrl-C requests a stop; yields what the scope saw."""
    state = Interruption()
    if threading.current_thread() is not threading.main_thread():
        # signals reach the main thread only; embedding code may call request_stop()
        try:
            yield state
        finally:
            state.stopped = _requested.is_set()
        return
    outermost = not _scopes
    if outermost:
        _requested.clear()
        previous = signal.signal(signal.SIGINT, _handler)
    _scopes.append(state)
    try:
        yield state
    finally:
        if outermost:
            signal.signal(signal.SIGINT, previous)
        _scopes.pop()
        state.stopped = _requested.is_set()
        # a stop belongs to the scope it stopped, unless the user's Ctrl-C also stops the scopes outside
        if not any(s.signalled for s in _scopes):
            _requested.clear()
