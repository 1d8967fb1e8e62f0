"""Ctrl-C and SIGTERM as a ``KeyboardInterrupt`` that is never lost (README: exit 130 for either).

Python runs a signal's handler in whatever code the main thread is executing. When that code is
a weak-reference callback or a ``__del__`` method (importlib runs one at the end of every import;
the garbage collector runs them at any moment), the ``KeyboardInterrupt`` raised there cannot
propagate: Python reports it to :data:`sys.unraisablehook` and goes on, and a command interrupted
while its modules loaded ran to its end and exited 0 (CI, stop 26).

:func:`interrupts_raise` installs a hook that, for a swallowed interrupt, arms a one-shot timer
(``SIGALRM`` after :data:`RETRY` s) whose handler raises the interrupt again, in the code running
then. Raising it inside the hook itself would lose it a second time, so the handler never raises
while the hook is on the stack: it arms the timer once more. An interrupt raised first (another
signal, another handler's) stands for the pending one: the timer is cancelled, or its retry dropped
where that interrupt is being handled. An interrupt still pending when the block ends is raised
there. A SIGALRM while our timer is not armed is the caller's (its handler runs), never an
interrupt. Only the main thread can change handlers; anywhere else, and inside a block already,
:func:`interrupts_raise` changes nothing.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator, Mapping, Sequence
from types import FrameType
from typing import Any

__all__ = ["RETRY", "interrupts_raise"]

#: Delay (s) after which a swallowed interrupt is raised again.
RETRY = 1e-3


class _Pending:
    """Whether a swallowed interrupt waits for the timer."""

    again: bool = False


def _in_hook(frame: FrameType | None) -> bool:
    while frame is not None:
        if frame.f_code is _hook.__code__:
            return True
        frame = frame.f_back
    return False


def _raise_interrupt(signum: int, frame: FrameType | None) -> None:
    """The handler of SIGTERM, of SIGINT (where Python's default was in force) and of the timer.

    The interrupt it raises is the pending one too: the timer, still armed when another signal
    came first, is cancelled (else it raised a second interrupt into the code handling this one,
    or, the block left, killed the process with SIGALRM). The timer's retry is dropped when it
    lands where an interrupt is already being handled (raised by another handler, or a recorded
    signal's check): that one is acted on. A SIGALRM while our timer is not armed is not ours: it
    goes to the handler in force before (:func:`_foreign_alarm`)."""
    if signum == signal.SIGALRM and not _Pending.again:
        _foreign_alarm(signum, frame)
        return
    if _in_hook(frame):
        signal.setitimer(signal.ITIMER_REAL, RETRY)
        _Pending.again = True
        return
    if _Pending.again:
        _Pending.again = False
        signal.setitimer(signal.ITIMER_REAL, 0)
        if signum == signal.SIGALRM and isinstance(sys.exc_info()[1], KeyboardInterrupt):
            return
    raise KeyboardInterrupt


def _hook(unraisable: Any) -> None:
    """The unraisable hook: a swallowed ``KeyboardInterrupt`` is raised again :data:`RETRY` s
    later; anything else goes to the hook that was in force."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        _Pending.again = True
        signal.setitimer(signal.ITIMER_REAL, RETRY)
        return
    _Previous.hook(unraisable)


class _Previous:
    hook: Any = sys.__unraisablehook__
    alarm: Any = signal.SIG_DFL


def _foreign_alarm(signum: int, frame: FrameType | None) -> None:
    """A SIGALRM while our timer is not armed: a caller's Python handler (its ``setitimer``, a
    library's time-out) runs, as without us (it was an interrupt: exit 130 for a run nobody
    interrupted). Otherwise it is ignored: with no handler of the caller's it is most likely ours,
    delivered as it was cancelled (an interrupt handled first); the default action would end the
    process by SIGALRM."""
    handler = _Previous.alarm
    if callable(handler):
        handler(signum, frame)


@contextlib.contextmanager
def interrupts_raise() -> Iterator[None]:
    """Within: SIGTERM raises ``KeyboardInterrupt`` as Ctrl-C does, and an interrupt raised where
    Python cannot propagate it is raised again soon after (module docstring).

    SIGINT keeps its handler when it is not Python's default one (a background job's SIGINT
    stays ignored). Handlers, the hook and the timer are restored on leaving.

    Raises:
        KeyboardInterrupt: on leaving, when a swallowed interrupt had not been raised again yet.
    """
    if threading.current_thread() is not threading.main_thread() or sys.unraisablehook is _hook:
        yield  # not the main thread; or within a block already (its handlers and hook stay)
        return
    previous = {signum: signal.getsignal(signum) for signum in (signal.SIGTERM, signal.SIGINT, signal.SIGALRM)}
    ours = [signal.SIGTERM, signal.SIGALRM]
    if previous[signal.SIGINT] is signal.default_int_handler:
        ours.append(signal.SIGINT)
    _Previous.hook, sys.unraisablehook = sys.unraisablehook, _hook
    _Previous.alarm = previous[signal.SIGALRM]
    _Pending.again = False
    for signum in ours:
        signal.signal(signum, _raise_interrupt)
    try:
        yield
    finally:
        interrupted = _leave(previous, ours)
    if interrupted or _Pending.again:
        _Pending.again = False
        raise KeyboardInterrupt


def _leave(previous: Mapping[signal.Signals, Any], ours: Sequence[signal.Signals]) -> bool:
    """Cancel our timer (a timer of the caller's is left alone), restore the hook and every handler
    in ``ours``; True when an interrupt was raised meanwhile (a signal pending as a handler is
    changed runs then: every handler is still restored, and the interrupt raised after)."""
    if _Pending.again:
        signal.setitimer(signal.ITIMER_REAL, 0)
    sys.unraisablehook = _Previous.hook
    interrupted = False
    for signum in ours:
        handler = previous[signum]
        while handler is not None:  # None: a handler not installed from Python, left alone
            try:
                signal.signal(signum, handler)
                break
            except KeyboardInterrupt:
                interrupted = True
    return interrupted
