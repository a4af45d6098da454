"""Align samples of several sensors that belong to one sample instant.

Used by ``imu_ingest`` (five IMUs of a leg) and ``shoe_ingest`` (two F/T sensors and a pressure
array). Pure Python: no rclpy, no message types, so it is unit-tested with plain pytest.

Policy (what a frame may be built from):

* every sample is checked first: a non-finite value, or a stamp that does not increase for its
  sensor (duplicate or backwards), is rejected and counted with the reason; a backwards jump
  larger than ``time_jump_reset`` is a time reset (a looped bag): that sensor starts over;
* a frame is emitted only when *every* sensor has a sample and all of them lie within
  ``tolerance`` of the median of their stamps (centring on the median, not requiring the
  whole spread within the tolerance, keeps a frame whose one sensor jittered late: with
  0.2 ms of stamp jitter per sensor a 0.5 ms spread limit lost 39 % of the frames of a
  gait_sim trial, the median rule with 0.9 ms 0.2 %); the frame's stamp is the mean of the
  sample stamps. The tolerance must stay below one sample period minus the stamp jitter;
* a sample that cannot be matched any more (a partner's next sample is already past it, or
  it waited ``max_wait`` of *receive* time for a partner that did not come) is dropped and
  counted as unmatched, naming the sensors that were missing. Waiting is measured on the
  receive clock, not on the stamps: a transport that delivers one topic late (a reliable
  retransmission, a burst after a stall) must not make the others' samples look stale,
  since their stamps can run far ahead in a few milliseconds of a replayed backlog;
* frames come out in strictly increasing stamp order.

Stale data never enters a frame: a silent sensor blocks frames instead of being reused.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Generic, TypeVar

T = TypeVar("T")

REJECT_NON_FINITE = "non-finite value"
REJECT_DUPLICATE = "duplicate stamp"
REJECT_BACKWARDS = "stamp went backwards"
REJECT_UNKNOWN = "unknown sensor"


class AlignmentError(ValueError):
    """Invalid aligner configuration."""


@dataclass
class SensorStats:
    """Counters of one input sensor."""

    accepted: int = 0
    unmatched: int = 0
    time_resets: int = 0
    rejected: dict[str, int] = field(default_factory=dict)
    last_stamp_ns: int | None = None
    last_reject_reason: str = ""

    @property
    def rejected_total(self) -> int:
        """All rejected samples of this sensor."""
        return sum(self.rejected.values())


@dataclass(frozen=True)
class AlignedFrame(Generic[T]):
    """Samples of all sensors for one instant."""

    stamp_ns: int
    samples: dict[str, tuple[int, T]]  # sensor -> (sample stamp, payload)
    max_skew_ns: int


@dataclass(frozen=True)
class Rejection:
    """Why one sample was refused or dropped."""

    sensor: str
    stamp_ns: int
    reason: str


def all_finite(values: Iterable[float]) -> bool:
    """True when every value is a finite float."""
    return all(math.isfinite(v) for v in values)


class StampAligner(Generic[T]):
    """Match samples of named sensors by stamp (see the module docstring for the policy).

    Args:
        sensors: names of the sensors that make up one frame.
        tolerance_ns: largest allowed distance of a sample stamp from the frame's median.
        max_wait_ns: how long (receive time) a sample may wait for its partners.
        time_jump_reset_ns: a backwards stamp jump larger than this is a time reset.
    """

    def __init__(
        self,
        sensors: Sequence[str],
        tolerance_ns: int,
        max_wait_ns: int,
        time_jump_reset_ns: int,
    ) -> None:
        if len(set(sensors)) != len(sensors) or not sensors:
            raise AlignmentError(f"sensor names must be unique and non-empty, got {sensors!r}")
        if tolerance_ns < 0 or max_wait_ns <= 0 or time_jump_reset_ns <= 0:
            raise AlignmentError(
                "tolerance must be >= 0 and max_wait, time_jump_reset > 0 "
                f"(got {tolerance_ns}, {max_wait_ns}, {time_jump_reset_ns} ns)"
            )
        if max_wait_ns < tolerance_ns:
            raise AlignmentError(
                f"max_wait ({max_wait_ns} ns) must not be shorter than the tolerance "
                f"({tolerance_ns} ns): no frame could ever complete"
            )
        self.sensors: tuple[str, ...] = tuple(sensors)
        self.tolerance_ns = tolerance_ns
        self.max_wait_ns = max_wait_ns
        self.time_jump_reset_ns = time_jump_reset_ns
        self._queues: dict[str, deque[tuple[int, T]]] = {s: deque() for s in self.sensors}
        self._received: dict[str, deque[int]] = {s: deque() for s in self.sensors}
        self._recv_now = 0
        self.stats: dict[str, SensorStats] = {s: SensorStats() for s in self.sensors}
        self.frames = 0
        self.out_of_order_frames = 0
        self._newest_ns: int | None = None
        self._last_frame_ns: int | None = None
        self.rejections: deque[Rejection] = deque(maxlen=64)

    # -- input -----------------------------------------------------------------------------
    def push(
        self, sensor: str, stamp_ns: int, payload: T, values: Iterable[float] = (),
        received_ns: int | None = None,
    ) -> list[AlignedFrame[T]]:
        """Offer one sample; return the frames it completed (usually zero or one).

        Args:
            sensor: sensor name (one of ``sensors``).
            stamp_ns: the sample's own stamp.
            payload: what the frame carries for this sensor.
            values: the numbers to check for NaN/inf.
            received_ns: receive time on a monotonic clock (``max_wait`` is measured on
                it); None = the stamp (waiting then counts in sample time).
        """
        st = self.stats.get(sensor)
        if st is None:
            self.rejections.append(Rejection(sensor, stamp_ns, REJECT_UNKNOWN))
            return []
        if not all_finite(values):
            self._reject(sensor, stamp_ns, REJECT_NON_FINITE)
            return []
        last = st.last_stamp_ns
        if last is not None and stamp_ns <= last:
            if last - stamp_ns > self.time_jump_reset_ns:
                self._time_reset(sensor)
            else:
                self._reject(sensor, stamp_ns, REJECT_DUPLICATE if stamp_ns == last
                             else REJECT_BACKWARDS)
                return []
        st.last_stamp_ns = stamp_ns
        st.accepted += 1
        self._queues[sensor].append((stamp_ns, payload))
        recv = stamp_ns if received_ns is None else received_ns
        self._received[sensor].append(recv)
        self._recv_now = max(self._recv_now, recv)
        if self._newest_ns is None or stamp_ns > self._newest_ns:
            self._newest_ns = stamp_ns
        return self._drain()

    def reject(self, sensor: str, stamp_ns: int, reason: str) -> None:
        """Count a sample the caller found invalid (e.g. malformed) without offering it."""
        if sensor not in self.stats:
            self.rejections.append(Rejection(sensor, stamp_ns, REJECT_UNKNOWN))
            return
        self._reject(sensor, stamp_ns, reason)

    def _reject(self, sensor: str, stamp_ns: int, reason: str) -> None:
        st = self.stats[sensor]
        st.rejected[reason] = st.rejected.get(reason, 0) + 1
        st.last_reject_reason = reason
        self.rejections.append(Rejection(sensor, stamp_ns, reason))

    def _time_reset(self, sensor: str) -> None:
        st = self.stats[sensor]
        st.time_resets += 1
        st.unmatched += len(self._queues[sensor])
        self._queues[sensor].clear()
        self._received[sensor].clear()
        self._recv_now = 0
        st.last_stamp_ns = None
        # the newest stamp and the frame order restart with the first sensor that jumps
        self._newest_ns = None
        self._last_frame_ns = None

    # -- matching --------------------------------------------------------------------------
    def _drain(self) -> list[AlignedFrame[T]]:
        out: list[AlignedFrame[T]] = []
        while True:
            if not all(self._queues.values()):
                # a sensor has no sample yet (4 of 5 pushes of a frame): only max_wait can
                # drop something, and only if some head has waited longer than it (the
                # general rule below checks the oldest-stamp head, which is one of them)
                waiting = [r[0] for r in self._received.values() if r]
                if not waiting or self._recv_now - min(waiting) <= self.max_wait_ns:
                    return out
            heads = {s: q[0] for s, q in self._queues.items() if q}
            if not heads:
                return out
            oldest_sensor = min(heads, key=lambda s: heads[s][0])
            oldest = heads[oldest_sensor][0]
            if len(heads) == len(self.sensors):
                stamps = sorted(h[0] for h in heads.values())
                centre = stamps[(len(stamps) - 1) // 2]
                if stamps[0] >= centre - self.tolerance_ns and (
                        stamps[-1] <= centre + self.tolerance_ns):
                    frame = self._emit(heads)
                    if frame is not None:
                        out.append(frame)
                    continue
                # the oldest head is too early for this instant, or a partner has no sample
                # of it (its head is already past): the oldest can never match
                self._drop(oldest_sensor, missing=[
                    s for s, h in heads.items() if h[0] - centre > self.tolerance_ns
                ] or [s for s, h in heads.items() if h[0] - oldest > self.tolerance_ns])
                continue
            if self._recv_now - self._received[oldest_sensor][0] > self.max_wait_ns:
                self._drop(oldest_sensor, missing=[s for s in self.sensors if s not in heads])
                continue
            return out

    def _emit(self, heads: dict[str, tuple[int, T]]) -> AlignedFrame[T] | None:
        for q in self._queues.values():
            q.popleft()
        for r in self._received.values():
            r.popleft()
        stamps = [h[0] for h in heads.values()]
        stamp = round(sum(stamps) / len(stamps))
        if self._last_frame_ns is not None and stamp <= self._last_frame_ns:
            self.out_of_order_frames += 1
            for s in heads:
                self.stats[s].unmatched += 1
            return None
        self._last_frame_ns = stamp
        self.frames += 1
        return AlignedFrame(
            stamp_ns=stamp,
            samples={s: heads[s] for s in self.sensors},
            max_skew_ns=max(abs(t - stamp) for t in stamps),
        )

    def _drop(self, sensor: str, missing: Sequence[str]) -> None:
        stamp, _ = self._queues[sensor].popleft()
        self._received[sensor].popleft()
        self.stats[sensor].unmatched += 1
        self.rejections.append(
            Rejection(sensor, stamp, "no partner sample from " + ", ".join(missing))
        )

    # -- state -----------------------------------------------------------------------------
    def silent_sensors(self, now_ns: int, timeout_ns: int) -> list[tuple[str, float]]:
        """Sensors whose last accepted sample is older than ``timeout_ns`` at ``now_ns``.

        Returns (sensor, age in seconds; ``inf`` when the sensor never sent anything).
        """
        out: list[tuple[str, float]] = []
        for s, st in self.stats.items():
            if st.last_stamp_ns is None:
                out.append((s, math.inf))
            elif now_ns - st.last_stamp_ns > timeout_ns:
                out.append((s, (now_ns - st.last_stamp_ns) * 1e-9))
        return out

    @property
    def newest_stamp_ns(self) -> int | None:
        """Newest accepted stamp over all sensors (None before the first or after a reset)."""
        return self._newest_ns

    def pending(self) -> int:
        """Samples waiting for partners."""
        return sum(len(q) for q in self._queues.values())


@dataclass(frozen=True)
class AlignmentTiming:
    """Alignment timing parameters of an ingest node, in seconds."""

    tolerance: float
    max_wait: float
    silence_timeout: float
    time_jump_reset: float


def validate_timing(t: AlignmentTiming) -> str | None:
    """Return what is wrong with the timing parameters, or None when they are usable."""
    values = (t.tolerance, t.max_wait, t.silence_timeout, t.time_jump_reset)
    if not all_finite(values):
        return "alignment timing parameters must be finite numbers"
    if t.tolerance < 0:
        return f"tolerance must be >= 0 s, got {t.tolerance}"
    if t.max_wait <= 0 or t.silence_timeout <= 0 or t.time_jump_reset <= 0:
        return "max_wait, silence_timeout and time_jump_reset must be > 0 s"
    if t.max_wait < t.tolerance:
        return (f"max_wait ({t.max_wait} s) must be >= tolerance ({t.tolerance} s), "
                "or no frame can complete")
    if t.time_jump_reset <= t.tolerance:
        return (f"time_jump_reset ({t.time_jump_reset} s) must exceed the tolerance "
                f"({t.tolerance} s)")
    return None


def aligner_from_timing(sensors: Sequence[str], timing: AlignmentTiming) -> StampAligner[T]:
    """A StampAligner for ``sensors`` with ``timing`` (validated first)."""
    error = validate_timing(timing)
    if error:
        raise AlignmentError(error)
    return StampAligner(
        sensors,
        tolerance_ns=round(timing.tolerance * 1e9),
        max_wait_ns=round(timing.max_wait * 1e9),
        time_jump_reset_ns=round(timing.time_jump_reset * 1e9),
    )
