"""A simulated truck ECU on a python-can bus, for tests and benchmarks.

It broadcasts CCVS1 (20 ms), AEBS1 (50 ms), optionally XBR (20 ms) and filler frames, and
answers OBD-II PID 0x0D requests. Each periodic frame ``k`` of a stream carries the profile's
value at its nominal time ``k * period``, so what is sent depends only on the profiles and
never on how the thread happens to be scheduled.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType

import can

from zsd_replay.errors import CanError, ConfigError
from zsd_replay.vehicle.j1939 import (
    AEBS1_PGN,
    CCVS1_PGN,
    XBR_PGN,
    AebsState,
    build_id,
    encode_aebs1,
    encode_ccvs1,
    encode_xbr,
)
from zsd_replay.vehicle.obd2 import build_speed_response, is_speed_request, response_id_for

__all__ = ["FILLER_PGN", "EcuSimStats", "SimulatedTruckEcu"]

#: Proprietary B PGN used for filler frames (carries a frame counter, nothing else).
FILLER_PGN = 0xFF00

_CCVS1_PERIOD_S = 0.020  # J1939-71 CCVS1 transmission rate
_AEBS1_PERIOD_S = 0.050  # J1939-71 AEBS1 transmission rate
_XBR_PERIOD_S = 0.020  # XBR is sent every 20 ms while a request is active
_READY = AebsState(system_state=3, warning_level=0)


@dataclass(frozen=True, slots=True)
class EcuSimStats:
    """How many frames of each kind the simulator has sent."""

    ccvs1: int
    aebs1: int
    xbr: int
    obd_answers: int
    filler: int


class _Stream:
    """A periodic stream: frame ``k`` is due at ``start + k * period``."""

    __slots__ = ("count", "period_s")

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.count = 0

    def due_s(self) -> float:
        return self.count * self.period_s


class SimulatedTruckEcu:
    """A truck ECU on its own thread: J1939 broadcasts from profiles plus OBD-II answers.

    ``speed_at(t_s)`` gives the true speed in km/h at ``t_s`` seconds after ``start()``.
    The wheel-speed sensor reads 0 below ``wheel_speed_cutoff_kmh`` as many trucks' do, and
    the OBD-II answer is that reported wheel speed rounded down to whole km/h (the truck has
    one speed signal). ``aebs_at`` gives the AEBS1 state, ``xbr_at`` the XBR acceleration
    demand in m/s^2 or None for no request; ``filler_rate_hz`` adds that many extra frames
    per second for load tests.
    """

    def __init__(
        self,
        bus: can.BusABC,
        speed_at: Callable[[float], float],
        *,
        aebs_at: Callable[[float], AebsState] | None = None,
        xbr_at: Callable[[float], float | None] | None = None,
        wheel_speed_cutoff_kmh: float = 3.0,
        filler_rate_hz: float = 0.0,
        source_address: int = 0x00,
        aebs_source_address: int = 0x2A,
        brake_address: int = 0x0B,
        obd_ecu_address: int = 0x00,
    ) -> None:
        if not (math.isfinite(wheel_speed_cutoff_kmh) and wheel_speed_cutoff_kmh >= 0):
            raise ConfigError(
                f"wheel_speed_cutoff_kmh must be >= 0, got {wheel_speed_cutoff_kmh!r}"
            )
        if not (math.isfinite(filler_rate_hz) and 0 <= filler_rate_hz <= 20_000):
            raise ConfigError(f"filler_rate_hz must be 0..20000, got {filler_rate_hz!r}")
        self._bus = bus
        self._speed_at = speed_at
        self._aebs_at = aebs_at if aebs_at is not None else (lambda _t: _READY)
        self._xbr_at = xbr_at
        self._cutoff_kmh = wheel_speed_cutoff_kmh
        self._obd_ecu_address = obd_ecu_address
        self._ccvs1_id = build_id(CCVS1_PGN, source_address, priority=6)
        self._aebs1_id = build_id(AEBS1_PGN, aebs_source_address, priority=3)
        self._xbr_id = build_id(
            XBR_PGN, aebs_source_address, priority=3, destination_address=brake_address
        )
        self._filler_id = build_id(FILLER_PGN, source_address, priority=7)
        self._ccvs1 = _Stream(_CCVS1_PERIOD_S)
        self._aebs1 = _Stream(_AEBS1_PERIOD_S)
        self._xbr = _Stream(_XBR_PERIOD_S)
        self._filler = _Stream(1.0 / filler_rate_hz) if filler_rate_hz > 0 else None
        self._xbr_sent = 0
        self._obd_answers = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._start_s = 0.0

    # --- what the truck reports -------------------------------------------------------------

    def wheel_speed_kmh(self, t_s: float) -> float:
        """Return the wheel-based speed the truck reports at ``t_s``: 0 below the cutoff."""
        speed = max(0.0, float(self._speed_at(t_s)))
        return 0.0 if speed < self._cutoff_kmh else speed

    def obd_speed_kmh(self, t_s: float) -> int:
        """Return the PID 0x0D answer at ``t_s``: reported wheel speed floored, at most 255."""
        return min(255, math.floor(self.wheel_speed_kmh(t_s)))

    @property
    def stats(self) -> EcuSimStats:
        """Counts of the frames sent so far."""
        return EcuSimStats(
            ccvs1=self._ccvs1.count,
            aebs1=self._aebs1.count,
            xbr=self._xbr_sent,
            obd_answers=self._obd_answers,
            filler=self._filler.count if self._filler is not None else 0,
        )

    # --- life cycle -------------------------------------------------------------------------

    def start(self) -> None:
        """Start the ECU thread; t = 0 of the profiles is now."""
        if self._thread is not None:
            raise CanError("simulated ECU already started")
        self._stop.clear()
        self._start_s = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="simulated-truck-ecu", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread; raise CanError if sending failed while it ran."""
        thread, self._thread = self._thread, None
        if thread is None:
            return
        self._stop.set()
        thread.join()
        if self._error is not None:
            err, self._error = self._error, None
            raise CanError(f"simulated ECU failed on {self._bus.channel_info!r}: {err}") from err

    def __enter__(self) -> SimulatedTruckEcu:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    # --- the thread -------------------------------------------------------------------------

    def _send(self, arbitration_id: int, data: bytes) -> None:
        self._bus.send(can.Message(arbitration_id=arbitration_id, is_extended_id=True, data=data))

    def _send_due(self, now_s: float) -> None:
        while self._ccvs1.due_s() <= now_s:
            t = self._ccvs1.due_s()
            self._send(self._ccvs1_id, encode_ccvs1(min(self.wheel_speed_kmh(t), 250.99)))
            self._ccvs1.count += 1
        while self._aebs1.due_s() <= now_s:
            self._send(self._aebs1_id, encode_aebs1(self._aebs_at(self._aebs1.due_s())))
            self._aebs1.count += 1
        if self._xbr_at is not None:
            while self._xbr.due_s() <= now_s:
                accel = self._xbr_at(self._xbr.due_s())
                self._xbr.count += 1
                if accel is not None:
                    data = encode_xbr(accel, can_id=self._xbr_id, counter=self._xbr_sent % 16)
                    self._send(self._xbr_id, data)
                    self._xbr_sent += 1
        if self._filler is not None:
            while self._filler.due_s() <= now_s:
                counter = self._filler.count
                self._send(self._filler_id, counter.to_bytes(4, "little") + b"\xff" * 4)
                self._filler.count += 1

    def _next_due_s(self) -> float:
        streams = [self._ccvs1, self._aebs1]
        if self._xbr_at is not None:
            streams.append(self._xbr)
        if self._filler is not None:
            streams.append(self._filler)
        return min(stream.due_s() for stream in streams)

    def _answer(self, request: can.Message, now_s: float) -> None:
        response = build_speed_response(
            self.obd_speed_kmh(now_s),
            arbitration_id=response_id_for(request, self._obd_ecu_address),
        )
        self._bus.send(response)
        self._obd_answers += 1

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                now_s = time.monotonic() - self._start_s
                self._send_due(now_s)
                wait_s = max(0.0, self._next_due_s() - (time.monotonic() - self._start_s))
                request = self._bus.recv(timeout=wait_s)
                if request is not None and is_speed_request(request):
                    self._answer(request, time.monotonic() - self._start_s)
        except Exception as err:  # reported by stop(); the thread must not die silently
            self._error = err
