"""Ctrl-C interrupts a long call within a second: identify and design run on their own
thread while the caller's checks for signals; a design stops at its next candidate."""

import _thread
import signal
import threading
import time

import pytest

import fdi


@pytest.fixture(scope="module")
def record():
    # Long enough that either call takes well over a second at its defaults (identify about
    # 18 s on 2 cores, design longer).
    return fdi.simulate("truss", seed=1)


@pytest.mark.parametrize("call", ["identify", "design"])
def test_ctrl_c_interrupts_within_a_second(record, call):
    u, y, dt = record["inputs"], record["outputs"][:, [0, 3]], record["dt"]
    # Ctrl-C as a user's session has it: Python's own SIGINT handler, set here so that the
    # test does not depend on what another test's library left installed (once in CI, after
    # the other tests, neither call was interrupted; three reruns of the suite passed, the
    # cause not found).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        getattr(fdi, call)(u, y, dt)
    elapsed = time.monotonic() - start
    timer.cancel()
    signal.signal(signal.SIGINT, previous)
    assert elapsed < 1.5, f"{call} took {elapsed:.2f} s to stop"
    # And the package goes on working.
    short = fdi.simulate("smd", seconds=20, seed=2)
    assert fdi.identify(short["inputs"], short["outputs"], short["dt"], order=6).order == 6
