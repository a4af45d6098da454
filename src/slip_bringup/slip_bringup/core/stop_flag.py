"""A stop request from SIGINT/SIGTERM that the main loops poll (no exception mid-callback)."""

from __future__ import annotations

import signal
import threading
from types import FrameType


class StopFlag:
    """Set by SIGINT or SIGTERM; the loops that own work in progress poll it.

    A KeyboardInterrupt can land anywhere, also between a message being recorded and the
    callbacks it feeds: a replay then loses the outputs of its last input. A flag lets the
    loop finish the turn it is in. With ``escalate`` a second signal raises
    KeyboardInterrupt, so that a loop stuck outside a poll can still be stopped.
    """

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signal_name = ""

    @property
    def requested(self) -> bool:
        """True once a stop signal came."""
        return self.event.is_set()

    def install(self, escalate: bool = False) -> None:
        """Handle SIGINT and SIGTERM from now on (call from the main thread)."""

        def handler(signum: int, _frame: FrameType | None) -> None:
            if escalate and self.event.is_set():
                raise KeyboardInterrupt
            self.signal_name = signal.Signals(signum).name
            self.event.set()

        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)
