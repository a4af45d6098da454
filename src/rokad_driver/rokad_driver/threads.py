"""Worker threads that never receive SIGINT/SIGTERM.

A process-directed signal goes to any thread that does not block it. When it lands on one of
our worker threads (CAN Notifier, command loop, firmware loop) instead of the main thread,
rclpy's shutdown on Ctrl-C was missed in about 1 of 5 runs here and ``spin()`` never returned.
Threads inherit the creating thread's signal mask, so creating them inside
:func:`signals_blocked` leaves the signals to the main thread.
"""

from __future__ import annotations

import gc
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager

_SIGNALS = {signal.SIGINT, signal.SIGTERM}


@contextmanager
def signals_blocked() -> Iterator[None]:
    """Block SIGINT/SIGTERM in the calling thread for the duration (threads created inherit)."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _raise_keyboard_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def python_signal_handlers() -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt in the main thread (rclpy's handler off).

    Measured here: with rclpy's own signal handler a SIGINT was lost in about 1 of 5 runs of
    the two-node process (rclpy.ok() stayed True, spin() never returned; a second SIGINT
    worked). Call before/after ``rclpy.init(..., signal_handler_options=NO)``: the executor
    wakes at least at every timer period, so the main thread soon runs the Python handler
    and main() reaches its ``except KeyboardInterrupt`` / ``finally`` clean-up.
    """
    signal.signal(signal.SIGINT, _raise_keyboard_interrupt)
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)


#: the interpreter's GIL switch interval in a ROKAD process [s] (Python's default: 5 ms)
SWITCH_INTERVAL_S = 1e-3


def collect_before_threads() -> None:
    """One full garbage-collection pass, at the start of main(), before any node thread runs.

    The pass walks the whole start-up heap (50-110 ms, GIL held): run while the command loop,
    the CAN Notifier or the device's firmware loop run, it starves them (a stale status faults
    the link). :func:`prepare_to_spin` then freezes what is left without another pass.
    """
    gc.collect()


def prepare_to_spin() -> None:
    """Right before a ROKAD process spins: freeze the start-up heap, a 1 ms GIL interval.

    The command loop, the CAN Notifier and the executor share one GIL, so a busy thread
    could hold it for Python's default 5 ms, a whole command period. A full garbage
    collection pass walks every container object of the process; frozen (``gc.freeze``,
    which makes no pass) the start-up heap (rclpy, numpy, cantools' database, the node) is
    no longer walked, which measured in a node process took a full pass from 100-138 ms to
    0.6-3.6 ms (docs/architecture.md, "The garbage collector"). Objects made later are
    collected as usual. slip_pipeline's process groups do the same (slip_bringup.core.realtime).
    """
    gc.freeze()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
