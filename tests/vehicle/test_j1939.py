import pytest
from hypothesis import given
from hypothesis import strategies as st

from zsd_replay.vehicle.j1939 import (
    AEBS1_PGN,
    CCVS1_PGN,
    GLOBAL_ADDRESS,
    XBR_ACCEL_MAX_MPS2,
    XBR_ACCEL_MIN_MPS2,
    XBR_PGN,
    AebsState,
    AebsSystemState,
    J1939Id,
    WheelSpeed,
    build_id,
    decode_aebs1,
    decode_ccvs1,
    decode_xbr,
    encode_aebs1,
    encode_ccvs1,
    encode_ccvs1_raw,
    encode_xbr,
    parse_id,
    xbr_checksum,
)

XBR_ID = 0x0C040B2A  # priority 3, XBR to the brakes (0x0B) from the AEBS (0x2A)

# --- identifiers -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("can_id", "expected"),
    [
        (0x18FEF100, J1939Id(6, CCVS1_PGN, 0x00, GLOBAL_ADDRESS)),  # PDU2: PS is group ext.
        (0x0CF02F2A, J1939Id(3, AEBS1_PGN, 0x2A, GLOBAL_ADDRESS)),
        (0x0C040B2A, J1939Id(3, XBR_PGN, 0x2A, 0x0B)),  # PDU1: PS is the destination
        (0x18EA00F9, J1939Id(6, 0xEA00, 0xF9, 0x00)),  # request PGN 59904 to address 0
        (0x18EFFF17, J1939Id(6, 0xEF00, 0x17, 0xFF)),  # proprietary A, PF 239 is still PDU1
        (0x18F00400, J1939Id(6, 0xF004, 0x00, GLOBAL_ADDRESS)),  # PF 240 is the first PDU2
        (0x1B01F203, J1939Id(6, 0x30100, 0x03, 0xF2)),  # data page bits kept in the PGN
    ],
)
def test_parse_id_pdu1_and_pdu2(can_id: int, expected: J1939Id) -> None:
    assert parse_id(can_id) == expected
    assert parse_id(can_id).is_pdu1 == (((expected.pgn >> 8) & 0xFF) < 240)


@given(
    priority=st.integers(0, 7),
    pdu_format=st.integers(0, 0xFF),
    pdu_specific=st.integers(0, 0xFF),
    data_page=st.integers(0, 3),
    source=st.integers(0, 0xFF),
)
def test_build_id_inverts_parse_id(
    priority: int, pdu_format: int, pdu_specific: int, data_page: int, source: int
) -> None:
    can_id = (
        (priority << 26) | (data_page << 24) | (pdu_format << 16) | (pdu_specific << 8) | source
    )
    parsed = parse_id(can_id)
    assert parsed.source_address == source
    assert parsed.priority == priority
    rebuilt = build_id(
        parsed.pgn,
        parsed.source_address,
        priority=parsed.priority,
        destination_address=parsed.destination_address if parsed.is_pdu1 else GLOBAL_ADDRESS,
    )
    assert rebuilt == can_id


def test_build_id_rejects_bad_fields() -> None:
    with pytest.raises(ValueError, match="PDU1"):
        build_id(0x0401, 0x2A)
    with pytest.raises(ValueError, match="priority"):
        build_id(CCVS1_PGN, 0, priority=8)
    with pytest.raises(ValueError, match="29 bits"):
        parse_id(1 << 29)


# --- CCVS1 ---------------------------------------------------------------------------------


def test_ccvs1_layout_bytes_2_3_little_endian() -> None:
    # 0x1A80 = 6784 -> 26.5 km/h, in bytes 2 and 3 (data[1:3]) low byte first
    speed = decode_ccvs1(bytes([0xFF, 0x80, 0x1A, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]), 0x17)
    assert speed == WheelSpeed(speed_kmh=26.5, raw=0x1A80, valid=True, source_address=0x17)
    assert encode_ccvs1(26.5)[1:3] == b"\x80\x1a"


@given(st.integers(0, 0xFAFF))
def test_ccvs1_round_trip_raw(raw: int) -> None:
    speed = decode_ccvs1(encode_ccvs1_raw(raw), 0)
    assert speed is not None and speed.valid and speed.raw == raw
    assert speed.speed_kmh == raw / 256
    assert encode_ccvs1(speed.speed_kmh) == encode_ccvs1_raw(raw)


@given(st.floats(0.0, 250.99, allow_nan=False))
def test_ccvs1_round_trip_speed(speed_kmh: float) -> None:
    speed = decode_ccvs1(encode_ccvs1(speed_kmh), 0)
    assert speed is not None and speed.speed_kmh is not None
    assert abs(speed.speed_kmh - speed_kmh) <= 1 / 512 + 1e-9


@given(st.integers(0xFE00, 0xFFFF))
def test_ccvs1_error_and_not_available_are_not_speeds(raw: int) -> None:
    speed = decode_ccvs1(encode_ccvs1_raw(raw), 0x00)
    assert speed == WheelSpeed(speed_kmh=None, raw=raw, valid=False, source_address=0x00)


def test_ccvs1_reserved_range_is_not_a_speed() -> None:
    # J1939-71: 0xFB00-0xFDFF is reserved, not data
    speed = decode_ccvs1(encode_ccvs1_raw(0xFB00), 0)
    assert speed is not None and not speed.valid and speed.speed_kmh is None


def test_ccvs1_none_encodes_not_available_and_a_short_frame_is_not_available() -> None:
    assert encode_ccvs1(None)[1:3] == b"\xff\xff"
    # its sender spoke, with no speed to trust: doubt, not silence (review)
    for torn in (b"\xff\x00", bytes.fromhex("FF8004FFFFFF"), bytes(9)):
        short = decode_ccvs1(torn, 0x17)
        assert not short.valid and short.speed_kmh is None and short.source_address == 0x17
    with pytest.raises(ValueError, match="speed_kmh"):
        encode_ccvs1(-1.0)
    with pytest.raises(ValueError, match="speed_kmh"):
        encode_ccvs1(300.0)


# --- AEBS1 ---------------------------------------------------------------------------------


@given(st.integers(0, 15), st.integers(0, 15))
def test_aebs1_round_trip(system_state: int, warning_level: int) -> None:
    state = AebsState(system_state=system_state, warning_level=warning_level)
    data = encode_aebs1(state)
    assert len(data) == 8
    assert data[0] == system_state | (warning_level << 4)
    assert decode_aebs1(data) == state
    assert state.brake_demand == (system_state in (6, 7))


@pytest.mark.parametrize(
    ("state", "brake_demand"),
    [
        (AebsSystemState.NOT_READY, False),
        (AebsSystemState.READY, False),
        (AebsSystemState.COLLISION_WARNING_ACTIVE, False),
        (AebsSystemState.COLLISION_WARNING_WITH_BRAKING, True),
        (AebsSystemState.EMERGENCY_BRAKING_ACTIVE, True),
        (AebsSystemState.ERROR, False),
        (AebsSystemState.NOT_AVAILABLE, False),
    ],
)
def test_aebs1_brake_demand(state: AebsSystemState, brake_demand: bool) -> None:
    decoded = decode_aebs1(bytes([0x20 | state]) + b"\xff" * 7)
    assert decoded is not None
    assert decoded.state is state
    assert decoded.warning_level == 2
    assert decoded.brake_demand is brake_demand


def test_aebs1_reserved_state_and_bad_values() -> None:
    assert AebsState(9, 0).state is None
    assert decode_aebs1(b"") is None
    with pytest.raises(ValueError, match="system_state"):
        encode_aebs1(AebsState(16, 0))


# --- XBR -----------------------------------------------------------------------------------


def test_xbr_checksum_matches_j1939_71_by_hand() -> None:
    body = bytes([0x00, 0x7D, 0xE0, 0xFA, 0xFF, 0xFF, 0xFF])
    counter = 7
    total = sum(body) + counter + 0x2A + 0x0B + 0x04 + 0x0C
    assert xbr_checksum(body, counter, XBR_ID) == ((total >> 4) + total) & 0x0F


@given(
    raw_accel=st.integers(0, 0xFAFF),
    ebi_mode=st.integers(0, 3),
    priority=st.integers(0, 3),
    control_mode=st.integers(0, 3),
    raw_urgency=st.integers(0, 250),
    counter=st.integers(0, 15),
)
def test_xbr_round_trip(
    raw_accel: int, ebi_mode: int, priority: int, control_mode: int, raw_urgency: int, counter: int
) -> None:
    accel = raw_accel / 2048 - 15.687
    data = encode_xbr(
        accel,
        can_id=XBR_ID,
        ebi_mode=ebi_mode,
        priority=priority,
        control_mode=control_mode,
        urgency=raw_urgency * 0.4,
        counter=counter,
    )
    assert int.from_bytes(data[0:2], "little") == raw_accel
    request = decode_xbr(data, XBR_ID)
    assert request is not None
    assert request.accel_mps2 is not None
    assert abs(request.accel_mps2 - accel) < 1e-9
    assert (request.ebi_mode, request.priority, request.control_mode) == (
        ebi_mode,
        priority,
        control_mode,
    )
    assert request.urgency is not None and abs(request.urgency - raw_urgency * 0.4) < 1e-9
    assert request.counter == counter
    assert request.checksum_ok


@given(st.floats(XBR_ACCEL_MIN_MPS2, XBR_ACCEL_MAX_MPS2, allow_nan=False))
def test_xbr_accel_range(accel: float) -> None:
    request = decode_xbr(encode_xbr(accel, can_id=XBR_ID), XBR_ID)
    assert request is not None and request.accel_mps2 is not None
    assert abs(request.accel_mps2 - accel) <= 1 / 4096 + 1e-9


@given(st.integers(0, 6), st.integers(1, 255))
def test_xbr_corrupted_byte_fails_checksum(index: int, flip: int) -> None:
    data = bytearray(encode_xbr(-4.0, can_id=XBR_ID, counter=3))
    data[index] ^= flip
    request = decode_xbr(bytes(data), XBR_ID)
    # A 4-bit checksum cannot catch every change; compare with the formula instead.
    expected = xbr_checksum(data, 3, XBR_ID) == data[7] >> 4
    assert request is not None and request.checksum_ok is expected


def test_xbr_checksum_depends_on_identifier() -> None:
    data = encode_xbr(-4.0, can_id=XBR_ID, counter=3)
    assert decode_xbr(data, XBR_ID).checksum_ok  # type: ignore[union-attr]
    other_sender = XBR_ID ^ 0x01
    assert not decode_xbr(data, other_sender).checksum_ok  # type: ignore[union-attr]


def test_xbr_not_available_accel_and_bad_values() -> None:
    data = b"\xff\xff" + encode_xbr(0.0, can_id=XBR_ID)[2:]
    request = decode_xbr(data, XBR_ID)
    assert request is not None and request.accel_mps2 is None
    assert decode_xbr(data[:7], XBR_ID) is None
    with pytest.raises(ValueError, match="accel_mps2"):
        encode_xbr(-20.0, can_id=XBR_ID)
    with pytest.raises(ValueError, match="counter"):
        encode_xbr(0.0, can_id=XBR_ID, counter=16)
