from pathlib import Path

import can
import pytest

from zsd_replay.errors import CanError
from zsd_replay.vehicle.j1939 import CCVS1_PGN, build_id, encode_ccvs1
from zsd_replay.vehicle.obd2 import build_speed_request
from zsd_replay.vehicle.sources import (
    LOG_FORMATS,
    CanFrameSource,
    SkippedFrames,
    open_bus,
    read_log,
)

T0 = 1_700_000_000.0


def sample_frames() -> list[can.Message]:
    frames = []
    for k in range(20):
        t = T0 + k * 0.010
        frames.append(
            can.Message(
                timestamp=t,
                arbitration_id=build_id(CCVS1_PGN, 0x00),
                is_extended_id=True,
                data=encode_ccvs1(k * 1.25),
                channel=0,
            )
        )
        if k % 5 == 0:
            request = build_speed_request()
            request.timestamp = t + 0.001
            request.channel = 0
            frames.append(request)
    frames.append(
        can.Message(
            timestamp=T0 + 0.5,
            arbitration_id=0x123,
            is_extended_id=False,
            data=b"\x01\x02\x03",
            channel=0,
        )
    )
    frames.append(
        can.Message(
            timestamp=T0 + 0.6, arbitration_id=0x7FF, is_extended_id=False, data=b"", channel=0
        )
    )
    return frames


def key(msg: can.Message) -> tuple[int, bool, bytes, int]:
    return (msg.arbitration_id, msg.is_extended_id, bytes(msg.data), msg.dlc)


@pytest.mark.parametrize("suffix", sorted(LOG_FORMATS))
def test_log_round_trip(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"frames{suffix}"
    frames = sample_frames()
    with can.Logger(path) as writer:
        for msg in frames:
            writer.on_message_received(msg)
    read = list(read_log(path))
    assert [key(m) for m in read] == [key(m) for m in frames]
    # ASC and TRC keep times relative to the start; every format keeps the spacing
    spacing = [m.timestamp - read[0].timestamp for m in read]
    expected = [m.timestamp - frames[0].timestamp for m in frames]
    assert spacing == pytest.approx(expected, abs=1e-3)


@pytest.mark.parametrize("name", ["frames.mf4x", "frames.txt", "frames", "frames.pcap"])
def test_unsupported_extension_is_a_can_error(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_text("anything")
    with pytest.raises(CanError, match=name) as info:
        read_log(path)
    message = str(info.value)
    assert ".asc" in message and ".blf" in message and ".trc" in message
    assert "\n" not in message


def test_missing_log_is_a_can_error(tmp_path: Path) -> None:
    with pytest.raises(CanError, match=r"missing\.asc"):
        read_log(tmp_path / "missing.asc")


def test_file_that_is_not_blf_is_a_can_error(tmp_path: Path) -> None:
    path = tmp_path / "not-really.blf"
    path.write_bytes(b"XXXX" + bytes(range(256)) * 4)
    with pytest.raises(CanError, match=r"not-really\.blf"):
        read_log(path)


def _blf(path: Path, frames: int, **options: int) -> list[int]:
    """Write ``frames`` CCVS1 frames to a BLF; the byte offsets where its containers end."""
    with can.BLFWriter(path, **options) as writer:
        for k in range(frames):
            writer.on_message_received(
                can.Message(
                    timestamp=T0 + k * 0.1,
                    arbitration_id=build_id(CCVS1_PGN, 0x00),
                    data=encode_ccvs1(k * 0.5),
                )
            )
    data, ends, offset = path.read_bytes(), [], 144
    while offset < len(data):
        size = int.from_bytes(data[offset + 8 : offset + 12], "little")
        offset += size + size % 4
        ends.append(offset)
    return ends


# Where a cut BLF ends: inside its one container's compressed data (python-can reads what
# decompresses and stops in silence), inside a container's headers, and between containers
# of a file whose header says how long it is.
@pytest.mark.parametrize(
    ("cut", "needle"),
    [
        (300, "inside the container at byte 144 (156 of its"),
        (150, "inside the header of the object at byte 144"),
        (168, "inside the container at byte 144 (24 of its"),
        ("boundary", "at byte"),
    ],
)
def test_a_cut_blf_is_said_and_an_error_when_strict(
    tmp_path: Path, cut: int | str, needle: str
) -> None:
    whole = tmp_path / "whole.blf"
    ends = _blf(whole, 40, max_container_size=256) if cut == "boundary" else _blf(whole, 40)
    assert len(list(read_log(whole))) == 40
    size = ends[1] if isinstance(cut, str) else cut
    torn = tmp_path / "torn.blf"
    torn.write_bytes(whole.read_bytes()[:size])
    skipped = SkippedFrames()
    frames = list(read_log(torn, skipped=skipped))
    assert len(frames) < 40 and skipped.count == 0
    assert skipped.rest_unreadable.startswith(f"after frame {len(frames)}: ")
    assert needle in skipped.rest_unreadable
    assert f"{len(frames)} frames read of the 40 objects its header counts" in (
        skipped.rest_unreadable
    )
    assert skipped.summary().startswith("the rest is unreadable: after frame")
    with pytest.raises(CanError, match=r"torn\.blf.*after frame") as info:
        list(read_log(torn))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("size", [0, 5, 100])
def test_an_empty_or_headless_blf_is_one_clear_can_error(tmp_path: Path, size: int) -> None:
    whole = tmp_path / "whole.blf"
    _blf(whole, 3)
    path = tmp_path / "short.blf"
    path.write_bytes(whole.read_bytes()[:size])
    why = "the file is empty" if size == 0 else rf"its header is cut short \({size} of its 144"
    with pytest.raises(CanError, match=rf"'.*short\.blf' \(Vector BLF\): {why}") as info:
        read_log(path)  # at once, as for a missing file
    assert "\n" not in str(info.value)


def test_open_virtual_bus_is_a_frame_source() -> None:
    with open_bus("virtual", "sources-test") as a, open_bus("virtual", "sources-test") as b:
        assert isinstance(a, CanFrameSource)
        a.send(can.Message(arbitration_id=0x42, is_extended_id=False, data=b"\x07"))
        msg = b.recv(timeout=1.0)
        assert msg is not None and key(msg) == (0x42, False, b"\x07", 1)


def test_unknown_interface_is_a_can_error() -> None:
    with pytest.raises(CanError, match="'nosuchbus'") as info:
        open_bus("nosuchbus", "can0", 500_000)
    assert "socketcan" in str(info.value) and "\n" not in str(info.value)


def test_unopenable_interface_is_a_can_error() -> None:
    # slcan on a serial port that does not exist: python-can fails, we say which one
    with pytest.raises(CanError, match="'/dev/nonexistent-tty'") as info:
        open_bus("slcan", "/dev/nonexistent-tty", 500_000)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("keep", [0, 10, 200, 0.5, 0.99])
def test_torn_mdf4_is_one_can_error_and_nothing_else(
    tmp_path: Path, keep: float, capfd: pytest.CaptureFixture[str]
) -> None:
    whole = tmp_path / "whole.mf4"
    with can.Logger(whole) as writer:
        for msg in sample_frames():
            writer.on_message_received(msg)
    data = whole.read_bytes()
    torn = tmp_path / "torn.mf4"
    torn.write_bytes(data[: int(keep * len(data)) if isinstance(keep, float) else keep])
    with pytest.raises(CanError, match=r"torn\.mf4.*ASAM MDF4"):
        list(read_log(torn))
    # asammdf's destructor of the half-opened file must not print its own traceback
    assert "Exception ignored" not in capfd.readouterr().err


def test_mdf4_without_asammdf_says_how_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    path = tmp_path / "bus.mf4"
    path.write_bytes(b"MDF     4.10    ")
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "asammdf" else real(name, *a)
    )
    with pytest.raises(CanError, match=r"needs asammdf: pip install 'zsd-replay\[mdf\]'"):
        read_log(path)
