"""arm_plan.cli.interrupts: an interrupt raised where Python cannot propagate it is not lost."""

from __future__ import annotations

import signal
import sys
import time

import pytest

from arm_plan.cli.interrupts import interrupts_raise


class _SignalsOnDelete:
    """An object whose ``__del__`` sends ``signum`` to this process: the handler then runs inside
    ``__del__``, where an exception cannot propagate (Python reports it as unraisable)."""

    def __init__(self, signum: int):
        self.signum = signum

    def __del__(self) -> None:
        signal.raise_signal(self.signum)


def _spin() -> int:
    """Ordinary Python code after the deletion, where the interrupt raised again can land (sleeps
    of 1 ms, ended early by a signal, up to 10 s in all)."""
    total = 0
    for i in range(10_000):
        time.sleep(1e-3)
        total += i
    return total


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_swallowed_in_del_is_raised_again(signum):
    """Without the hook the KeyboardInterrupt raised in ``__del__`` is only printed, and the code
    goes on (that is what lost a Ctrl-C during an import: CI, stop 26)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    reached = False
    with pytest.raises(KeyboardInterrupt), interrupts_raise():
        doomed = _SignalsOnDelete(signum)
        del doomed
        _spin()
        reached = True
    assert not reached


def test_without_the_hook_the_interrupt_is_lost():
    """The test above can fail: the same deletion outside :func:`interrupts_raise` loses it."""
    seen: list[type[BaseException]] = []
    previous_hook = sys.unraisablehook
    previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.unraisablehook = lambda unraisable: seen.append(unraisable.exc_type)
    try:
        doomed = _SignalsOnDelete(signal.SIGINT)
        del doomed
        assert sum(range(1000)) == 499500
    finally:
        sys.unraisablehook = previous_hook
        signal.signal(signal.SIGINT, previous_int)
    assert seen == [KeyboardInterrupt]


class _RaisesOnDelete:
    def __del__(self) -> None:
        raise ValueError("not an interrupt")


def test_other_unraisable_exceptions_reach_the_previous_hook_and_everything_is_restored():
    seen: list[type[BaseException]] = []
    previous_hook = sys.unraisablehook
    previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.unraisablehook = hook = lambda unraisable: seen.append(unraisable.exc_type)
    term = signal.getsignal(signal.SIGTERM)
    try:
        with interrupts_raise():
            assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
            assert signal.getsignal(signal.SIGTERM) is not term
            doomed = _RaisesOnDelete()
            del doomed
        assert seen == [ValueError]
        assert sys.unraisablehook is hook
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        assert signal.getsignal(signal.SIGTERM) is term
    finally:
        sys.unraisablehook = previous_hook
        signal.signal(signal.SIGINT, previous_int)


def test_an_ignored_ctrl_c_stays_ignored():
    """A background job starts with SIGINT ignored: the CLI keeps it so."""
    previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with interrupts_raise():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous_int)


def test_the_handler_never_raises_inside_the_hook_it_tries_again():
    """A timer firing while the hook runs would lose the interrupt a second time: the handler
    arms the timer again instead (exercised by running the handler from inside the hook)."""
    from arm_plan.cli import interrupts

    outcomes: list[bool] = []

    def previous(unraisable) -> None:  # runs with interrupts._hook on the stack
        interrupts._raise_interrupt(signal.SIGALRM, sys._getframe())
        outcomes.append(interrupts._Pending.again)

    class Unraisable:
        exc_value = ValueError("stand-in")

    saved = interrupts._Previous.hook
    interrupts._Previous.hook = previous
    try:
        interrupts._hook(Unraisable())
        assert signal.getitimer(signal.ITIMER_REAL)[0] > 0
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        interrupts._Previous.hook = saved
        interrupts._Pending.again = False
    assert outcomes == [True]
    with pytest.raises(KeyboardInterrupt):  # outside the hook it raises
        interrupts._raise_interrupt(signal.SIGALRM, sys._getframe())


def test_an_interrupt_swallowed_just_before_the_end_is_raised_at_the_end():
    signal.signal(signal.SIGINT, signal.default_int_handler)
    with pytest.raises(KeyboardInterrupt), interrupts_raise():
        doomed = _SignalsOnDelete(signal.SIGINT)
        del doomed
    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0
