"""Emulator processes are stopped within a bounded time whatever state their Popen is in,
and a run-until-signal loop sees SIGINT/SIGTERM/SIGHUP as a flag, not an exception."""

from __future__ import annotations

import os
import signal
import subprocess
import time

from smartcup.hil.launchers import StopSignals, spawn, stop_process


def test_stop_process_ends_a_child_that_ignores_sigterm():
    proc = spawn(["sh", "-c", "trap '' TERM; while :; do sleep 0.05; done"], stderr=None)
    time.sleep(0.2)  # let the shell install its trap
    t0 = time.monotonic()
    stop_process(proc, grace=0.5)
    assert time.monotonic() - t0 < 3.0
    assert proc.returncode == -signal.SIGKILL


def test_stop_process_returns_when_the_popen_lock_is_held():
    """A signal handler that raises inside Popen.poll() can leave the Popen's internal
    lock held for ever (CPython keeps it in ``_waitpid_lock``); ``Popen.wait()`` then
    blocks without end. stop_process must still stop and reap the child."""
    proc = spawn(["sleep", "1000"], stderr=None)
    lock = proc._waitpid_lock  # the state an interrupted poll() leaves behind
    assert lock.acquire(False)
    try:
        t0 = time.monotonic()
        stop_process(proc, grace=0.3)
        assert time.monotonic() - t0 < 2.0
        assert proc.returncode == -signal.SIGTERM
        # the child is reaped: no zombie is left for this pid
        try:
            os.waitpid(proc.pid, os.WNOHANG)
            raise AssertionError("the child was not reaped")
        except ChildProcessError:
            pass
    finally:
        lock.release()


def test_stop_signals_record_the_signal_and_restore_the_handlers():
    before = {s: signal.getsignal(s) for s in StopSignals.SIGNALS}
    with StopSignals() as stop:
        assert not stop.requested
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)  # the handler runs in this thread at the next bytecode
        assert stop.requested and stop.signum == signal.SIGTERM
        os.kill(os.getpid(), signal.SIGINT)  # no KeyboardInterrupt inside
        time.sleep(0.01)
        assert stop.signum == signal.SIGINT
    assert {s: signal.getsignal(s) for s in StopSignals.SIGNALS} == before


def test_stop_process_on_a_process_that_already_exited():
    proc = spawn(["true"], stderr=subprocess.PIPE)
    proc.wait(5)
    stop_process(proc)
    assert proc.returncode == 0
