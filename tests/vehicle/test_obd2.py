import can
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zsd_replay.errors import ConfigError
from zsd_replay.vehicle.obd2 import (
    FUNCTIONAL_REQUEST_ID,
    FUNCTIONAL_REQUEST_ID_EXT,
    Obd2Poller,
    ObdSpeed,
    build_speed_request,
    build_speed_response,
    is_speed_request,
    parse_speed_response,
    response_id_for,
)


def frame(arbitration_id: int, data: bytes, *, extended: bool | None = None) -> can.Message:
    if extended is None:
        extended = arbitration_id > 0x7FF
    return can.Message(arbitration_id=arbitration_id, is_extended_id=extended, data=data)


def test_request_frames() -> None:
    request = build_speed_request()
    assert (request.arbitration_id, request.is_extended_id) == (0x7DF, False)
    assert bytes(request.data[:3]) == b"\x02\x01\x0d"
    assert len(request.data) == 8
    extended = build_speed_request(extended=True)
    assert (extended.arbitration_id, extended.is_extended_id) == (0x18DB33F1, True)
    assert bytes(extended.data[:3]) == b"\x02\x01\x0d"
    assert is_speed_request(request) and is_speed_request(extended)


@pytest.mark.parametrize(
    ("msg", "expected"),
    [
        (frame(0x7E0, b"\x02\x01\x0d"), True),  # physical request to ECU 1
        (frame(0x18DA00F1, b"\x02\x01\x0d"), True),  # 29-bit physical request
        (frame(0x7DF, b"\x02\x01\x0c"), False),  # engine speed, not vehicle speed
        (frame(0x7DF, b"\x02\x02\x0d"), False),  # mode 02 (freeze frame)
        (frame(0x7DF, b"\x10\x01\x0d"), False),  # first frame, not a single frame
        (frame(0x7E8, b"\x02\x01\x0d"), False),  # on a response id
        (frame(0x7DF, b"\x02\x01\x0d", extended=True), False),  # 0x7DF as a 29-bit id
    ],
)
def test_is_speed_request(msg: can.Message, expected: bool) -> None:
    assert is_speed_request(msg) is expected


@given(st.integers(0, 255), st.integers(0x7E8, 0x7EF))
def test_response_round_trip_11_bit(speed: int, ecu_id: int) -> None:
    response = build_speed_response(speed, arbitration_id=ecu_id)
    assert not response.is_extended_id
    assert bytes(response.data[:4]) == bytes([0x03, 0x41, 0x0D, speed])
    assert parse_speed_response(response) == ObdSpeed(speed_kmh=float(speed), ecu_id=ecu_id)


@given(st.integers(0, 255), st.integers(0, 255))
def test_response_round_trip_29_bit(speed: int, ecu_address: int) -> None:
    ecu_id = response_id_for(build_speed_request(extended=True), ecu_address)
    assert ecu_id == 0x18DAF100 | ecu_address
    response = build_speed_response(speed, arbitration_id=ecu_id)
    assert response.is_extended_id
    assert parse_speed_response(response) == ObdSpeed(speed_kmh=float(speed), ecu_id=ecu_id)


def test_response_id_11_bit() -> None:
    assert response_id_for(build_speed_request(), 0) == 0x7E8
    assert response_id_for(build_speed_request(), 7) == 0x7EF


@pytest.mark.parametrize(
    "msg",
    [
        frame(0x7E8, b"\x03\x41\x0c\x1a\x55\x55\x55\x55"),  # PID 0x0C answer
        frame(0x7E8, b"\x03\x42\x0d\x1a\x55\x55\x55\x55"),  # mode 02 answer
        frame(0x7E8, b"\x03\x7f\x01\x12\x55\x55\x55\x55"),  # negative response
        frame(0x7E8, b"\x03\x41\x0d"),  # truncated: no speed byte
        frame(0x7E8, b"\x02\x41\x0d\x1a"),  # length says the speed byte is not there
        frame(0x7E8, b"\x07\x41\x0d\x1a"),  # length says 7 bytes follow, 3 do: torn
        frame(0x7E8, b"\x10\x14\x41\x0d\x1a\x00\x00\x00"),  # ISO-TP first frame
        frame(0x7F0, b"\x03\x41\x0d\x1a\x55\x55\x55\x55"),  # not a response id
        frame(0x7DF, b"\x03\x41\x0d\x1a\x55\x55\x55\x55"),  # the request id
        frame(0x18DA00F1, b"\x03\x41\x0d\x1a\x55\x55\x55\x55"),  # tester -> ECU direction
        frame(0x7E8, b"\x03\x41\x0d\x1a", extended=True),  # 0x7E8 as a 29-bit id
    ],
)
def test_wrong_frames_are_ignored(msg: can.Message) -> None:
    assert parse_speed_response(msg) is None


def test_response_rejects_out_of_range_speed() -> None:
    with pytest.raises(ValueError, match=r"0\.\.255"):
        build_speed_response(256)


def test_poller_sends_requests_until_stopped() -> None:
    with (
        can.Bus(interface="virtual", channel="obd2-poller-test") as sender,
        can.Bus(interface="virtual", channel="obd2-poller-test") as listener,
    ):
        poller = Obd2Poller(sender, 20.0, extended=True)
        poller.start()
        assert poller.running
        requests: list[can.Message] = []
        while len(requests) < 3:
            msg = listener.recv(timeout=2.0)
            assert msg is not None, "no OBD-II request within 2 s"
            requests.append(msg)
        poller.stop()
        assert not poller.running
        assert all(
            is_speed_request(m) and m.arbitration_id == FUNCTIONAL_REQUEST_ID_EXT for m in requests
        )
        # drain what was in flight, then nothing more arrives
        while listener.recv(timeout=0.2) is not None:
            pass
        assert listener.recv(timeout=0.3) is None


def test_poller_context_manager_11_bit() -> None:
    with (
        can.Bus(interface="virtual", channel="obd2-poller-ctx") as sender,
        can.Bus(interface="virtual", channel="obd2-poller-ctx") as listener,
        Obd2Poller(sender, 10.0),
    ):
        msg = listener.recv(timeout=2.0)
        assert msg is not None and msg.arbitration_id == FUNCTIONAL_REQUEST_ID


@pytest.mark.parametrize("rate", [0.0, -1.0, 1000.0])
def test_poller_rejects_bad_rate(rate: float) -> None:
    with (
        can.Bus(interface="virtual", channel="obd2-poller-bad") as bus,
        pytest.raises(ConfigError, match="rate_hz"),
    ):
        Obd2Poller(bus, rate)
