import math
import time
from collections.abc import Callable

import can
import pytest

from zsd_replay.errors import CanError, ConfigError
from zsd_replay.vehicle.decode import CanDecoder, VehicleRecord
from zsd_replay.vehicle.ecu_sim import FILLER_PGN, SimulatedTruckEcu
from zsd_replay.vehicle.j1939 import (
    AebsState,
    WheelSpeed,
    XbrRequest,
    parse_id,
)
from zsd_replay.vehicle.obd2 import Obd2Poller, ObdSpeed


def collect(
    channel: str,
    ecu_factory: Callable[[can.BusABC], SimulatedTruckEcu],
    *,
    seconds: float = 1.0,
    obd_rate_hz: float = 10.0,
    extended_obd: bool = False,
) -> tuple[list[can.Message], list[VehicleRecord], SimulatedTruckEcu]:
    decoder = CanDecoder()
    frames: list[can.Message] = []
    records: list[VehicleRecord] = []
    with (
        can.Bus(interface="virtual", channel=channel) as ecu_bus,
        can.Bus(interface="virtual", channel=channel) as reader,
    ):
        ecu = ecu_factory(ecu_bus)
        with ecu, Obd2Poller(reader, obd_rate_hz, extended=extended_obd):
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                msg = reader.recv(timeout=0.05)
                if msg is not None:
                    frames.append(msg)
        # drain what was sent before the ECU stopped: a virtual bus loses nothing, so
        # what arrived is exactly what was sent however the threads were scheduled
        while (msg := reader.recv(timeout=0.0)) is not None:
            frames.append(msg)
    for msg in frames:
        records.extend(decoder.decode(msg))
    return frames, records, ecu


def of_type(records: list[VehicleRecord], kind: type) -> list:  # type: ignore[type-arg]
    return [r for r in records if isinstance(r, kind)]


def test_constant_speed_over_a_virtual_bus() -> None:
    _, records, ecu = collect(
        "ecu-sim-constant", lambda bus: SimulatedTruckEcu(bus, lambda _t: 42.7)
    )
    speeds = of_type(records, WheelSpeed)
    states = of_type(records, AebsState)
    answers = of_type(records, ObdSpeed)
    # ~50 Hz CCVS1, ~20 Hz AEBS1, ~10 Hz OBD answers: broad lower bounds, no timing claims
    assert len(speeds) >= 25
    assert len(states) >= 10
    assert len(answers) >= 5
    assert set(speeds) == {
        WheelSpeed(speed_kmh=10931 / 256, raw=10931, valid=True, source_address=0)
    }
    assert set(states) == {AebsState(system_state=3, warning_level=0)}
    assert set(answers) == {ObdSpeed(speed_kmh=42.0, ecu_id=0x7E8)}  # floored, from ECU 1
    assert not of_type(records, XbrRequest)
    assert (ecu.stats.ccvs1, ecu.stats.aebs1, ecu.stats.obd_answers) == (
        len(speeds),
        len(states),
        len(answers),
    )


def test_standstill_quirk_and_profiles() -> None:
    def speed_at(t: float) -> float:
        return 2.5 if t < 0.29 else 17.9

    def aebs_at(t: float) -> AebsState:
        return AebsState(7, 5) if 0.19 <= t < 0.39 else AebsState(3, 0)

    def xbr_at(t: float) -> float | None:
        return -6.0 if 0.19 <= t < 0.39 else None

    _, records, ecu = collect(
        "ecu-sim-profile",
        lambda bus: SimulatedTruckEcu(
            bus, speed_at, aebs_at=aebs_at, xbr_at=xbr_at, wheel_speed_cutoff_kmh=3.0
        ),
    )
    speeds = [r.speed_kmh for r in of_type(records, WheelSpeed)]
    # 2.5 km/h is below the wheel-speed sensor's cutoff: the truck says 0
    assert set(speeds) == {0.0, 17.8984375}  # 17.9 quantized to 1/256
    assert speeds.index(17.8984375) > 0 and 0.0 not in speeds[speeds.index(17.8984375) :]
    assert {r.speed_kmh for r in of_type(records, ObdSpeed)} <= {0.0, 17.0}
    states = of_type(records, AebsState)
    assert {s.brake_demand for s in states} == {True, False}
    braking = [i for i, s in enumerate(states) if s.brake_demand]
    assert braking == list(range(braking[0], braking[0] + 4))  # t = 0.20, 0.25, 0.30, 0.35
    xbrs = of_type(records, XbrRequest)
    assert len(xbrs) == 10  # t = 0.20 .. 0.38 every 20 ms
    assert [x.counter for x in xbrs] == list(range(10))
    assert all(x.checksum_ok for x in xbrs)
    assert {round(x.accel_mps2, 3) for x in xbrs} == {-6.0}
    assert ecu.stats.xbr == 10


def test_answers_29_bit_obd_requests() -> None:
    _, records, _ = collect(
        "ecu-sim-ext",
        lambda bus: SimulatedTruckEcu(bus, lambda _t: 88.0, obd_ecu_address=0x00),
        seconds=0.5,
        extended_obd=True,
    )
    answers = of_type(records, ObdSpeed)
    assert len(answers) >= 2
    assert set(answers) == {ObdSpeed(speed_kmh=88.0, ecu_id=0x18DAF100)}


def test_filler_frames_raise_the_frame_rate() -> None:
    frames, _, ecu = collect(
        "ecu-sim-filler",
        lambda bus: SimulatedTruckEcu(bus, lambda _t: 10.0, filler_rate_hz=2000.0),
        seconds=1.0,
    )
    filler = [
        m for m in frames if m.is_extended_id and parse_id(m.arbitration_id).pgn == FILLER_PGN
    ]
    assert len(filler) >= 1000
    counters = [int.from_bytes(m.data[:4], "little") for m in filler]
    assert counters == list(range(len(counters)))  # none lost, none reordered
    assert ecu.stats.filler == len(filler)


def test_what_it_reports_is_a_pure_function_of_the_profile() -> None:
    with can.Bus(interface="virtual", channel="ecu-sim-pure") as bus:
        ecu = SimulatedTruckEcu(bus, lambda t: 1.5 * t, wheel_speed_cutoff_kmh=3.0)
        assert ecu.wheel_speed_kmh(1.9) == 0.0
        assert ecu.wheel_speed_kmh(2.0) == 3.0
        assert ecu.obd_speed_kmh(7.0) == 10  # 10.5 floored
        assert ecu.obd_speed_kmh(1000.0) == 255
        assert ecu.stats.ccvs1 == 0


def test_stop_reports_a_failed_send() -> None:
    bus = can.Bus(interface="virtual", channel="ecu-sim-fail")
    ecu = SimulatedTruckEcu(bus, lambda _t: 10.0)
    ecu.start()
    bus.shutdown()  # the thread's next send or recv raises CanOperationError
    time.sleep(0.1)  # not an assertion: the error is kept until stop() reports it
    with pytest.raises(CanError, match="simulated ECU failed"):
        ecu.stop()


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"wheel_speed_cutoff_kmh": -1.0}, "wheel_speed_cutoff_kmh"),
        ({"wheel_speed_cutoff_kmh": math.nan}, "wheel_speed_cutoff_kmh"),
        ({"filler_rate_hz": -5.0}, "filler_rate_hz"),
    ],
)
def test_rejects_bad_settings(kwargs: dict[str, float], key: str) -> None:
    with (
        can.Bus(interface="virtual", channel="ecu-sim-bad") as bus,
        pytest.raises(ConfigError, match=key),
    ):
        SimulatedTruckEcu(bus, lambda _t: 0.0, **kwargs)  # type: ignore[arg-type]
