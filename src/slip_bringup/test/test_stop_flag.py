"""StopFlag: the first SIGINT/SIGTERM sets the flag, a second one escalates only if asked."""

import os
import signal

import pytest
from slip_bringup.core.stop_flag import StopFlag


@pytest.fixture
def restore_handlers():
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in old.items():
        signal.signal(s, h)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_first_signal_sets_the_flag_without_raising(sig, restore_handlers):
    stop = StopFlag()
    stop.install()
    assert not stop.requested
    os.kill(os.getpid(), sig)
    assert stop.requested
    assert stop.signal_name == signal.Signals(sig).name
    os.kill(os.getpid(), sig)  # no escalation asked: still only the flag
    assert stop.requested


def test_second_signal_escalates_when_asked(restore_handlers):
    stop = StopFlag()
    stop.install(escalate=True)
    os.kill(os.getpid(), signal.SIGINT)
    assert stop.requested
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
