"""arm_plan.cli.interrupts: an interrupt raised where Python cannot propagate it is not lost."""

from __future__ import annotations

import signal
import subprocess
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
    went_on = False
    try:
        doomed = _SignalsOnDelete(signal.SIGINT)
        del doomed
        went_on = True  # reached: the interrupt raised in __del__ did not propagate
    finally:
        sys.unraisablehook = previous_hook
        signal.signal(signal.SIGINT, previous_int)
    assert went_on and seen == [KeyboardInterrupt]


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
        interrupts._Pending.again = True  # our timer armed, firing now (else: a caller's alarm)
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
        interrupts._Pending.again = True
        interrupts._raise_interrupt(signal.SIGALRM, sys._getframe())
    assert not interrupts._Pending.again


def test_an_interrupt_swallowed_just_before_the_end_is_raised_at_the_end():
    signal.signal(signal.SIGINT, signal.default_int_handler)
    with pytest.raises(KeyboardInterrupt), interrupts_raise():
        doomed = _SignalsOnDelete(signal.SIGINT)
        del doomed
    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0


def test_an_interrupt_that_lands_first_disarms_the_retry():
    """A swallowed interrupt arms the retry; a second signal within the 1 ms is raised at once.
    The retry must not then raise a second KeyboardInterrupt into the code handling the first
    (its ``except`` or ``finally``: the line 'error: interrupted', staged files removed)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from arm_plan.cli import interrupts

    armed_while_handling: list[float] = []
    with interrupts_raise():
        try:
            doomed = _SignalsOnDelete(signal.SIGINT)
            del doomed  # swallowed: the retry is armed
            signal.raise_signal(signal.SIGINT)  # a second Ctrl-C, in ordinary code: raised here
        except KeyboardInterrupt:
            armed_while_handling.append(signal.getitimer(signal.ITIMER_REAL)[0])
            pending = interrupts._Pending.again
    assert armed_while_handling == [0.0]
    assert not pending


def test_a_retry_landing_while_an_interrupt_is_handled_is_dropped():
    """An interrupt raised by another handler (the sweep's SIGTERM handler, the meshcat session's
    ``check``) while the retry is armed: the retry lands in the code handling that interrupt,
    which must finish; nor is a second interrupt raised when the block ends."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    handled = False
    with interrupts_raise():
        try:
            doomed = _SignalsOnDelete(signal.SIGINT)
            del doomed  # swallowed: the retry is armed
            raise KeyboardInterrupt  # as another handler, or a check of a recorded signal, does
        except KeyboardInterrupt:
            _spin_until_the_timer_is_off()  # the retry fires here, while this interrupt is handled
            handled = True
    assert handled


def _spin_until_the_timer_is_off() -> None:
    """Ordinary Python code until ITIMER_REAL is disarmed (its one shot fired), 10 s at most."""
    for _ in range(10_000):
        if signal.getitimer(signal.ITIMER_REAL)[0] == 0:
            break
        time.sleep(1e-3)
    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0


def test_an_interrupt_while_the_handlers_are_restored_leaves_none_behind(monkeypatch):
    """``signal.signal`` runs the handlers of pending signals before it changes one (CPython), so
    an interrupt can be raised by the restoring itself: every handler is still restored, and the
    interrupt is raised when the block ends. Simulated by a ``signal.signal`` whose first call
    raises before changing anything, as CPython's does then."""
    from arm_plan.cli import interrupts

    signal.signal(signal.SIGINT, signal.default_int_handler)
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)}
    hook = sys.unraisablehook
    real = signal.signal
    calls: list[int] = []

    def pending_first(signum: int, handler: object) -> object:
        calls.append(signum)
        if len(calls) == 4:  # the first call on leaving (three on entering)
            raise KeyboardInterrupt
        return real(signum, handler)

    monkeypatch.setattr(interrupts.signal, "signal", pending_first)
    with pytest.raises(KeyboardInterrupt), interrupts_raise():
        pass
    monkeypatch.undo()
    assert {s: signal.getsignal(s) for s in before} == before
    assert sys.unraisablehook is hook
    assert len(calls) == 7


def test_a_command_that_reported_its_interrupt_is_said_once(monkeypatch, capsys):
    """A swallowed interrupt, then another one the command handles (its ``error: interrupted``
    line, exit 130) before the retry fires: the end of the block raises the pending one, and
    :func:`arm_plan.cli.main` wrote the line a second time."""
    import arm_plan.cli.commands as commands
    from arm_plan.cli import main

    def interrupted_command(argv: object) -> int:
        doomed = _SignalsOnDelete(signal.SIGINT)
        del doomed  # swallowed: the retry is armed
        try:
            raise KeyboardInterrupt  # another handler's (the sweep's SIGTERM, meshcat's check)
        except KeyboardInterrupt:
            sys.stderr.write("error: interrupted\n")
            return 130

    signal.signal(signal.SIGINT, signal.default_int_handler)
    monkeypatch.setattr(commands, "main", interrupted_command)
    assert main([]) == 130
    assert capsys.readouterr().err == "error: interrupted\n"
    assert signal.getitimer(signal.ITIMER_REAL)[0] == 0


def test_a_callers_alarm_is_not_an_interrupt():
    """SIGALRM with our timer not armed is the caller's: its handler runs (it was a
    KeyboardInterrupt, exit 130 for a run that was not interrupted), an ignored one is ignored."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    seen: list[int] = []
    previous = signal.signal(signal.SIGALRM, lambda signum, frame: seen.append(signum))
    try:
        with interrupts_raise():
            signal.raise_signal(signal.SIGALRM)
        assert seen == [signal.SIGALRM]
        signal.signal(signal.SIGALRM, signal.SIG_IGN)
        with interrupts_raise():
            signal.raise_signal(signal.SIGALRM)
        assert signal.getsignal(signal.SIGALRM) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGALRM, previous)


def test_a_stray_alarm_without_a_callers_handler_is_not_an_interrupt():
    """No handler of the caller's: a SIGALRM with our timer not armed (ours, delivered as it was
    cancelled) neither interrupts nor kills (in a new process: the default action would)."""
    code = (
        "import signal\nfrom arm_plan.cli.interrupts import interrupts_raise\n"
        "with interrupts_raise():\n    signal.raise_signal(signal.SIGALRM)\n    print(sum(range(10)))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert (result.returncode, result.stdout, result.stderr) == (0, "45\n", "")


def test_a_nested_block_leaves_the_outer_one_intact():
    """``arm_plan.cli.main`` called inside a block (a script running commands in-process): the
    inner block saved our own hook as 'the previous one', so on leaving the outer block our hook
    stayed installed, and an unraisable error went round the hook until RecursionError."""
    seen: list[type[BaseException]] = []
    previous_hook = sys.unraisablehook
    previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.unraisablehook = hook = lambda unraisable: seen.append(unraisable.exc_type)
    try:
        with interrupts_raise():
            with interrupts_raise():
                pass
            doomed = _RaisesOnDelete()
            del doomed
        assert sys.unraisablehook is hook
        assert seen == [ValueError]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        sys.unraisablehook = previous_hook
        signal.signal(signal.SIGINT, previous_int)
