from pathlib import Path

import can
import pytest

from zsd_replay.errors import CanError
from zsd_replay.vehicle.decode import CanDecoder, DbcSignals, load_dbc
from zsd_replay.vehicle.j1939 import (
    AEBS1_PGN,
    CCVS1_PGN,
    XBR_PGN,
    AebsState,
    WheelSpeed,
    build_id,
    encode_aebs1,
    encode_ccvs1,
    encode_xbr,
)
from zsd_replay.vehicle.obd2 import ObdSpeed, build_speed_request, build_speed_response

# CCVS1 with SA 0x00 (0x18FEF100 | 0x80000000 marks an extended id in DBC), a small
# proprietary 11-bit frame with a choice table, and a 29-bit frame the decoder knows nothing of.
TINY_DBC = """\
VERSION ""

NS_ :

BS_:

BU_: ENGINE BODY

BO_ 2566844672 CCVS1: 8 ENGINE
 SG_ WheelBasedVehicleSpeed : 8|16@1+ (0.00390625,0) [0|250.996] "km/h" Vector__XXX
 SG_ ParkingBrakeSwitch : 2|2@1+ (1,0) [0|3] "" Vector__XXX

BO_ 1280 DOORS: 2 BODY
 SG_ DoorState : 0|2@1+ (1,0) [0|3] "" Vector__XXX
 SG_ Temperature : 8|8@1- (0.5,-10) [-74|53.5] "degC" Vector__XXX

VAL_ 1280 DoorState 0 "closed" 1 "open" 2 "error" 3 "na" ;
"""


@pytest.fixture
def dbc_path(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.dbc"
    path.write_text(TINY_DBC)
    return path


def ext(arbitration_id: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=arbitration_id, is_extended_id=True, data=data)


def test_decodes_j1939_records_without_dbc() -> None:
    decoder = CanDecoder()
    xbr_id = build_id(XBR_PGN, 0x2A, priority=3, destination_address=0x0B)
    assert decoder.decode(ext(build_id(CCVS1_PGN, 0x17), encode_ccvs1(12.5))) == (
        WheelSpeed(speed_kmh=12.5, raw=3200, valid=True, source_address=0x17),
    )
    assert decoder.decode(ext(build_id(AEBS1_PGN, 0x2A), encode_aebs1(AebsState(7, 4)))) == (
        AebsState(7, 4),
    )
    (xbr,) = decoder.decode(ext(xbr_id, encode_xbr(-5.0, can_id=xbr_id, counter=9)))
    assert xbr.counter == 9 and xbr.checksum_ok  # type: ignore[union-attr]


def test_decodes_obd_answer_and_ignores_the_rest() -> None:
    decoder = CanDecoder()
    assert decoder.decode(build_speed_response(37, arbitration_id=0x7E9)) == (
        ObdSpeed(37.0, 0x7E9),
    )
    assert decoder.decode(build_speed_request()) == ()
    assert decoder.decode(ext(0x18FEEE00, b"\x00" * 8)) == ()  # engine temperature: not ours
    assert decoder.decode(can.Message(arbitration_id=0x123, data=b"\x01")) == ()
    # too short for SPN 84: its sender spoke, with no speed to trust ("not available")
    [short] = decoder.decode(ext(build_id(CCVS1_PGN, 0), b"\xff"))
    assert isinstance(short, WheelSpeed) and not short.valid and short.speed_kmh is None
    error_frame = can.Message(arbitration_id=0, is_error_frame=True)
    assert decoder.decode(error_frame) == ()


J1939_IDS = {
    "CCVS1": build_id(CCVS1_PGN, 0x00),
    "AEBS1": build_id(AEBS1_PGN, 0x2A, priority=3),
    "XBR": build_id(XBR_PGN, 0x2A, priority=3, destination_address=0x0B),
}
J1939_PAYLOADS = {
    "CCVS1": encode_ccvs1(4.5),
    "AEBS1": encode_aebs1(AebsState(7, 3)),
    "XBR": encode_xbr(-5.0, can_id=J1939_IDS["XBR"]),
}


@pytest.mark.parametrize("name", sorted(J1939_IDS))
@pytest.mark.parametrize("length", [0, 1, 3, 6, 7, 12, 64])
def test_a_j1939_frame_not_of_its_pgns_length_is_not_decoded(name: str, length: int) -> None:
    # A torn candump line (18FEF100#FF8004FFFFFF, 6 bytes) was decoded into 4.5 km/h.
    can_id, whole = J1939_IDS[name], J1939_PAYLOADS[name]
    decoder = CanDecoder()
    assert len(decoder.decode(ext(can_id, whole))) == 1  # the whole frame decodes
    assert decoder.length_problem(ext(can_id, whole)) is None
    data = (whole * 8)[:length]
    msg = can.Message(arbitration_id=can_id, data=data, is_fd=length > 8)
    if name == "CCVS1":  # a speed's sender heard with no speed to trust: doubt, not silence
        [doubt] = decoder.decode(msg)
        assert isinstance(doubt, WheelSpeed) and not doubt.valid and doubt.speed_kmh is None
    else:
        assert decoder.decode(msg) == ()
    assert decoder.length_problem(msg) == (
        f"J1939 {name} frame {can_id:#x} has {length} data bytes, not 8"
    )


def test_an_obd_answer_cut_short_is_not_decoded_a_whole_unpadded_one_is() -> None:
    decoder = CanDecoder()
    cases = {
        b"\x03\x41\x0d\x2a\x55\x55\x55\x55": 42.0,  # padded to 8, as ISO 15765-4 says
        b"\x03\x41\x0d\x2a": 42.0,  # unpadded: all its ISO-TP length holds
        b"\x06\x41\x0d\x2a\x0c\x1a\xf8": 42.0,  # two PIDs in one answer
        b"\x06\x41\x0d\x2a": None,  # says 6 bytes follow, holds 3: torn
        b"\x03\x41\x0d": None,  # no speed byte
    }
    for data, speed in cases.items():
        msg = can.Message(arbitration_id=0x7E8, is_extended_id=False, data=data)
        if speed is None:
            assert decoder.decode(msg) == (), data
            assert "fewer than the" in (decoder.length_problem(msg) or ""), data
        else:
            assert decoder.decode(msg) == (ObdSpeed(speed, 0x7E8),), data
            assert decoder.length_problem(msg) is None, data
    # Other frames on an answer id are not speed answers, whatever their length.
    assert decoder.length_problem(can.Message(arbitration_id=0x7E8, data=b"\x03\x41")) is None


def test_dbc_signals_beside_builtin_decoding(dbc_path: Path) -> None:
    decoder = CanDecoder(load_dbc(dbc_path))
    records = decoder.decode(ext(0x18FEF100, encode_ccvs1(26.5)))
    assert records[0] == WheelSpeed(26.5, 6784, True, 0x00)
    assert records[1] == DbcSignals(
        "CCVS1",
        (("ParkingBrakeSwitch", 3.0), ("WheelBasedVehicleSpeed", 26.5)),
        speeds=(("WheelBasedVehicleSpeed", 26.5),),
    )


def test_dbc_matches_j1939_message_from_another_source_address(dbc_path: Path) -> None:
    decoder = CanDecoder(load_dbc(dbc_path))
    records = decoder.decode(ext(0x18FEF117, encode_ccvs1(80.0)))
    assert [type(r) for r in records] == [WheelSpeed, DbcSignals]
    assert dict(records[1].signals)["WheelBasedVehicleSpeed"] == 80.0  # type: ignore[union-attr]


def test_dbc_choices_and_scaling(dbc_path: Path) -> None:
    decoder = CanDecoder(load_dbc(dbc_path))
    records = decoder.decode(
        can.Message(arbitration_id=0x500, is_extended_id=False, data=b"\x01\xfe")
    )
    assert records == (DbcSignals("DOORS", (("DoorState", "open"), ("Temperature", -11.0))),)
    # same id as a 29-bit frame is another message
    assert decoder.decode(ext(0x500, b"\x01\xfe")) == ()


def test_dbc_frame_too_short_is_skipped(dbc_path: Path) -> None:
    decoder = CanDecoder(load_dbc(dbc_path))
    assert decoder.decode(can.Message(arbitration_id=0x500, is_extended_id=False, data=b"")) == ()


@pytest.mark.parametrize(
    "content",
    [
        "this is not a dbc at all {{{",
        TINY_DBC.replace("BO_ 1280 DOORS: 2 BODY", "BO_ 1280 DOORS 2 BODY"),
        # signal beyond the 2-byte frame: strict loading refuses it
        TINY_DBC.replace("SG_ Temperature : 8|8", "SG_ Temperature : 40|8"),
    ],
    ids=["garbage", "syntax-error", "signal-outside-frame"],
)
def test_bad_dbc_is_a_can_error(tmp_path: Path, content: str) -> None:
    path = tmp_path / "bad.dbc"
    path.write_text(content)
    with pytest.raises(CanError, match=r"bad\.dbc") as info:
        load_dbc(path)
    assert "\n" not in str(info.value)


def test_missing_dbc_is_a_can_error(tmp_path: Path) -> None:
    with pytest.raises(CanError, match=r"missing\.dbc"):
        load_dbc(tmp_path / "missing.dbc")


# A fleet DBC with speeds that are not the truck's: a fan's (J1939 FD1, percent), an
# engine's (rpm), a cruise control's set speed (km/h), and a car-style VehSpd in m/s.
SPEEDS_DBC = """\
VERSION ""

NS_ :

BS_:

BU_: ECU

BO_ 2566831360 FD1: 8 ECU
 SG_ EstimatedPercentFanSpeed : 0|8@1+ (0.4,0) [0|100] "%" Vector__XXX

BO_ 2364539904 EEC1: 8 ECU
 SG_ EngineSpeed : 24|16@1+ (0.125,0) [0|8031.875] "rpm" Vector__XXX

BO_ 2566844672 CCVS1: 8 ECU
 SG_ WheelBasedVehicleSpeed : 8|16@1+ (0.00390625,0) [0|250.996] "km/h" Vector__XXX
 SG_ CruiseCtrlSetSpeed : 40|8@1+ (1,0) [0|250] "km/h" Vector__XXX

BO_ 1024 BODY_SPEED: 2 ECU
 SG_ VehSpd : 0|16@1- (0.01,0) [-100|100] "m/s" Vector__XXX
"""


@pytest.fixture
def speeds_decoder(tmp_path: Path) -> CanDecoder:
    path = tmp_path / "speeds.dbc"
    path.write_text(SPEEDS_DBC)
    return CanDecoder(load_dbc(path))


def _dbc(records: tuple[object, ...]) -> DbcSignals:
    (found,) = [r for r in records if isinstance(r, DbcSignals)]
    return found


def test_only_the_vehicles_speed_of_a_dbc_is_a_speed(speeds_decoder: CanDecoder) -> None:
    # A fan at 0 % and an engine at idle are no speed of the truck: read as a valid 0 km/h
    # they hid a CCVS1 that said "not available" and let the gate hold brakes back.
    assert _dbc(speeds_decoder.decode(ext(0x18FEBD00, bytes(8)))).speeds == ()
    assert (
        _dbc(
            speeds_decoder.decode(
                ext(0x0CF00400, bytes(3) + (6400).to_bytes(2, "little") + bytes(3))
            )
        ).speeds
        == ()
    )
    # CCVS1 through the DBC: the wheel-based speed is, the cruise control's set speed is not.
    data = bytearray(encode_ccvs1(26.5))
    data[5] = 0
    assert _dbc(speeds_decoder.decode(ext(0x18FEF100, bytes(data)))).speeds == (
        ("WheelBasedVehicleSpeed", 26.5),
    )
    # A signed speed in m/s: km/h, reversing negative (the gate takes its magnitude).
    raw = (-250).to_bytes(2, "little", signed=True)
    assert _dbc(
        speeds_decoder.decode(can.Message(arbitration_id=0x400, is_extended_id=False, data=raw))
    ).speeds == (("VehSpd", pytest.approx(-9.0)),)


def test_a_dbc_speed_outside_its_range_is_not_available(speeds_decoder: CanDecoder) -> None:
    # J1939's "not available" (0xFFFF) scales to 255.99 km/h, beyond the signal's 250.996.
    data = b"\xff\xff\xff" + bytes(5)
    assert _dbc(speeds_decoder.decode(ext(0x18FEF100, data))).speeds == (
        ("WheelBasedVehicleSpeed", None),
    )
    from zsd_replay.vehicle.mapping import vehicle_record_to_protos

    (msg,) = vehicle_record_to_protos(
        _dbc(speeds_decoder.decode(ext(0x18FEF100, data))), timestamp=1, arbitration_id=0x18FEF100
    )
    assert not msg.message.valid


@pytest.mark.parametrize(
    ("name", "unit", "factor"),
    [
        ("WheelBasedVehicleSpeed", "km/h", 1.0),
        ("VehSpd", "kmph", 1.0),
        ("EgoVehicleSpeed", "m/s", 3.6),
        ("VEH_SPEED", "mph", 1.609344),
        ("ForwardVehicleSpeed", "km/h", None),  # the vehicle ahead, not this truck
        ("LeadVehicleSpeed", "km/h", None),
        ("ObjVehSpd", "km/h", None),
        ("VehSpdReq", "km/h", None),  # a request, a command, a threshold, a limit
        ("VehicleSpeedCommand", "km/h", None),
        ("VehicleSpeedThreshold", "km/h", None),
        ("MaxVehicleSpeed", "km/h", None),
        ("CruiseCtrlSetSpeed", "km/h", None),
        ("VehicleSpeed", "%", None),  # not a speed's unit
        ("EngineSpeed", "rpm", None),
    ],
)
def test_which_dbc_signals_are_the_trucks_speed(name: str, unit: str, factor) -> None:
    from types import SimpleNamespace

    from zsd_replay.vehicle.decode import vehicle_speed_kmh

    assert vehicle_speed_kmh(SimpleNamespace(name=name, unit=unit)) == factor


def test_a_torn_ccvs1_beside_a_low_obd_answer_is_doubt_not_the_low_speed() -> None:
    # A 7-byte CCVS1 reading 50 km/h gave no sample, so OBD-II's 0 km/h decided alone and
    # the gate could hold a brake (review); now its "not available" is doubt: no known speed
    from zsd_replay.gate.rule import CanSpeedGuard
    from zsd_replay.recording.records import SpeedSample

    decoder, guard = CanDecoder(), CanSpeedGuard()
    frames = [
        ext(build_id(CCVS1_PGN, 0), bytes.fromhex("FF0032FFFFFFFF")),
        build_speed_response(0, arbitration_id=0x7E8),
    ]
    for k, frame in enumerate(frames):
        for record in decoder.decode(frame):
            source = "ccvs1" if isinstance(record, WheelSpeed) else "obd2"
            guard.update(SpeedSample(k * 10_000_000, record.speed_kmh, source))
    assert guard.known(30_000_000) is None
