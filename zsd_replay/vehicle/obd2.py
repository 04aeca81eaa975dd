"""OBD-II mode 01 PID 0x0D (vehicle speed) over ISO 15765-4: requests, answers, polling."""

from __future__ import annotations

from dataclasses import dataclass
from types import TracebackType

import can

from zsd_replay.errors import CanError, ConfigError

__all__ = [
    "FUNCTIONAL_REQUEST_ID",
    "FUNCTIONAL_REQUEST_ID_EXT",
    "PID_VEHICLE_SPEED",
    "Obd2Poller",
    "ObdSpeed",
    "build_speed_request",
    "build_speed_response",
    "is_speed_request",
    "parse_speed_response",
    "response_id_for",
    "speed_response_length_problem",
]

FUNCTIONAL_REQUEST_ID = 0x7DF  # 11-bit functional (broadcast) request
FUNCTIONAL_REQUEST_ID_EXT = 0x18DB33F1  # 29-bit functional request, tester address 0xF1
PID_VEHICLE_SPEED = 0x0D

_MODE_CURRENT_DATA = 0x01
_POSITIVE_RESPONSE = _MODE_CURRENT_DATA + 0x40
_PHYSICAL_REQUEST_IDS = range(0x7E0, 0x7E8)  # 11-bit physical requests to ECU 1..8
_RESPONSE_IDS = range(0x7E8, 0x7F0)  # 11-bit answers from ECU 1..8
_EXT_PHYSICAL_BASE = 0x18DA0000  # 0x18DA<target><source>
_TESTER_ADDRESS = 0xF1
_PADDING = 0x55  # ISO 15765-2 leaves the filler byte free; 0x55 is a common choice


@dataclass(frozen=True, slots=True)
class ObdSpeed:
    """A PID 0x0D answer: speed in km/h and the arbitration id of the answering ECU."""

    speed_kmh: float
    ecu_id: int  # 0x7E8..0x7EF, or 0x18DAF1xx with xx the ECU's address


def build_speed_request(*, extended: bool = False) -> can.Message:
    """Build the functional mode 01 PID 0x0D request (0x7DF, or 0x18DB33F1 if extended)."""
    return can.Message(
        arbitration_id=FUNCTIONAL_REQUEST_ID_EXT if extended else FUNCTIONAL_REQUEST_ID,
        is_extended_id=extended,
        data=bytes([0x02, _MODE_CURRENT_DATA, PID_VEHICLE_SPEED]) + bytes([_PADDING] * 5),
    )


def is_speed_request(msg: can.Message) -> bool:
    """Whether ``msg`` asks for PID 0x0D in mode 01, functionally or physically addressed."""
    if msg.is_error_frame or msg.is_remote_frame:
        return False
    if msg.is_extended_id:
        addressed = msg.arbitration_id == FUNCTIONAL_REQUEST_ID_EXT or (
            msg.arbitration_id & 0xFFFF0000 == _EXT_PHYSICAL_BASE
            and msg.arbitration_id & 0xFF == _TESTER_ADDRESS
        )
    else:
        addressed = (
            msg.arbitration_id == FUNCTIONAL_REQUEST_ID
            or msg.arbitration_id in _PHYSICAL_REQUEST_IDS
        )
    data = msg.data
    return (
        addressed
        and len(data) >= 3
        and data[0] >> 4 == 0  # ISO-TP single frame
        and (data[0] & 0x0F) >= 2
        and data[1] == _MODE_CURRENT_DATA
        and data[2] == PID_VEHICLE_SPEED
    )


def response_id_for(request: can.Message, ecu_address: int = 0x00) -> int:
    """Arbitration id on which the ECU (11-bit: 0x7E8 + n; 29-bit: its address) answers."""
    if request.is_extended_id:
        return _EXT_PHYSICAL_BASE | (_TESTER_ADDRESS << 8) | (ecu_address & 0xFF)
    return _RESPONSE_IDS.start + (ecu_address & 0x7)


def build_speed_response(speed_kmh: int, *, arbitration_id: int = 0x7E8) -> can.Message:
    """Build the ECU's single-frame answer ``[3, 0x41, 0x0D, speed]`` on ``arbitration_id``."""
    if not 0 <= speed_kmh <= 0xFF:
        raise ValueError(f"PID 0x0D speed must be 0..255 km/h, got {speed_kmh!r}")
    return can.Message(
        arbitration_id=arbitration_id,
        is_extended_id=arbitration_id > 0x7FF,
        data=bytes([0x03, _POSITIVE_RESPONSE, PID_VEHICLE_SPEED, speed_kmh])
        + bytes([_PADDING] * 4),
    )


def _is_response_id(msg: can.Message) -> bool:
    if msg.is_extended_id:
        return (msg.arbitration_id & 0xFFFFFF00) == (_EXT_PHYSICAL_BASE | (_TESTER_ADDRESS << 8))
    return msg.arbitration_id in _RESPONSE_IDS


def _is_speed_answer(msg: can.Message) -> bool:
    """A single frame on an answer id that begins as a PID 0x0D answer, whatever its length."""
    if msg.is_error_frame or msg.is_remote_frame or not _is_response_id(msg):
        return False
    data = msg.data
    return (
        len(data) >= 3
        and data[0] >> 4 == 0
        and data[1] == _POSITIVE_RESPONSE
        and data[2] == PID_VEHICLE_SPEED
    )


def speed_response_length_problem(msg: can.Message) -> str | None:
    """Why a PID 0x0D answer is cut short (fewer bytes than its ISO-TP length), else None.

    An answer holds at least the length its first byte declares; padding to 8 is usual but
    not required, so a shorter frame that holds it all is whole.
    """
    if not _is_speed_answer(msg):
        return None
    declared = 1 + (msg.data[0] & 0x0F)
    if len(msg.data) < max(declared, 4):
        return (
            f"OBD-II speed answer {msg.arbitration_id:#x} has {len(msg.data)} data bytes, "
            f"fewer than the {max(declared, 4)} of its ISO-TP length"
        )
    return None


def parse_speed_response(msg: can.Message) -> ObdSpeed | None:
    """Decode a PID 0x0D answer; None for any other frame (other PID, mode, id, negative).

    None too for an answer cut short (:func:`speed_response_length_problem`).
    """
    if not _is_speed_answer(msg) or speed_response_length_problem(msg) is not None:
        return None
    data = msg.data
    if (data[0] & 0x0F) < 3:  # the length says the speed byte is not there
        return None
    return ObdSpeed(speed_kmh=float(data[3]), ecu_id=msg.arbitration_id)


class Obd2Poller:
    """Sends the PID 0x0D request on a bus at a fixed rate until stopped."""

    def __init__(self, bus: can.BusABC, rate_hz: float, *, extended: bool = False) -> None:
        if not 0 < rate_hz <= 100:
            raise ConfigError(f"OBD-II poll rate_hz must be in (0, 100], got {rate_hz!r}")
        self._bus = bus
        self._period_s = 1.0 / rate_hz
        self._request = build_speed_request(extended=extended)
        self._task: can.CyclicSendTaskABC | None = None

    @property
    def running(self) -> bool:
        """Whether requests are being sent."""
        return self._task is not None

    def start(self) -> None:
        """Start sending requests (python-can's cyclic task; the first goes out at once)."""
        if self._task is not None:
            return
        try:
            self._task = self._bus.send_periodic(self._request, self._period_s)
        except (can.CanError, OSError, NotImplementedError) as err:
            raise CanError(
                f"cannot start OBD-II polling on {self._bus.channel_info!r}: {err}"
            ) from err

    def stop(self) -> None:
        """Stop sending requests; does nothing if not running."""
        task, self._task = self._task, None
        if task is not None:
            task.stop()

    def __enter__(self) -> Obd2Poller:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
