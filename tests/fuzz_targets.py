"""Fuzz targets and hypothesis strategies, shared by the tests and ``scripts/fuzz.py``.

Each target takes one generated input and returns the outcome's name: ``"ok"`` or the
class of the project's own error it raised (a ``ZsdError`` with a one-line message). Any
other exception, or a message over several lines, escapes: that is a bug.
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import can
from hypothesis import strategies as st
from mcap.writer import Writer as McapWriter

from tests.recording.conftest import Written, can_and_camera, one_of_each, write_recording
from tests.recording.test_damage import Content, content
from zsd_replay.config import load_config, parse_config, profile_path
from zsd_replay.errors import ZsdError
from zsd_replay.recording import RecordingReader, RecoverOutcome, recover
from zsd_replay.recording import messages as pb
from zsd_replay.recording.convert import detector_result_from_proto
from zsd_replay.recording.recover import RECOVERED_NAME
from zsd_replay.vehicle import CanDecoder
from zsd_replay.vehicle.sources import SkippedFrames, read_log

__all__ = ["TARGETS", "Target"]


def _one_line(err: ZsdError) -> str:
    text = str(err)
    if "\n" in text or not text:
        raise AssertionError(f"{type(err).__name__} message is not one line: {text!r}")
    return type(err).__name__


# --- MCAP reader and recover --------------------------------------------------------------


@cache
def _base_recording() -> bytes:
    items: list[Written] = one_of_each() + can_and_camera(60, every=15)
    return write_recording(items, chunk_size=2048)


def _mutate(data: bytes, edits: list[tuple[int, int]], cut: int | None) -> bytes:
    out = bytearray(data)
    for at, value in edits:
        out[at % len(out)] = value
    return bytes(out[:cut] if cut is not None else out)


def mcap_inputs() -> st.SearchStrategy[bytes]:
    """A real recording with bytes overwritten and a cut, or bytes that start like MCAP."""
    base = _base_recording()
    mutated = st.builds(
        _mutate,
        st.just(base),
        st.lists(st.tuples(st.integers(0, len(base) - 1), st.integers(0, 255)), max_size=6),
        st.none() | st.integers(0, len(base)),
    )
    raw = st.binary(max_size=600).map(lambda b: base[:48] + b)
    return st.one_of(mutated, mutated, raw, st.binary(max_size=64))


@cache
def _base_content() -> Content:
    return content(_base_recording())


def mcap_target(data: bytes) -> str:
    """Read everything the reader offers, then recover the same bytes, and check the output.

    Every input is derived from one recording (or is random): what recover writes must be
    part of that recording, byte for byte, and all of it when recover says nothing was lost.
    """
    try:
        reader = RecordingReader(io.BytesIO(data))
        reader.summary()
        reader.metadata()
        for position in range(len(reader.attachments())):
            reader.attachment_data(position)
        reader.log_times()
        for _ in reader.messages():
            pass
    except ZsdError as err:
        _one_line(err)
    out = io.BytesIO()
    try:
        report = recover(io.BytesIO(data), out)
    except ZsdError as err:
        return _one_line(err)
    if report.outcome is not RecoverOutcome.NOTHING_READ:
        got = content(out.getvalue())
        base = _base_content()
        # The record saying what was lost is recover's own, on every file that lost some.
        told = {m for m in got.metadata if m[0] == RECOVERED_NAME}
        if got.messages - base.messages or not set(got.metadata) - told <= set(base.metadata):
            raise AssertionError("recover wrote a message or metadata the input never held")
        if bool(told) is (report.outcome is RecoverOutcome.NOTHING_LOST):
            raise AssertionError("recover's record of what was lost is wrong")
        if not set(got.attachments) <= set(base.attachments):
            raise AssertionError("recover wrote an attachment the input never held")
        if report.outcome is RecoverOutcome.NOTHING_LOST and got != base:
            raise AssertionError("recover said nothing lost, but its output lacks something")
    return f"recover {report.outcome.name}"


# --- protobuf decoding ------------------------------------------------------------------

_CLASSES = sorted(
    (pb.CanFrame, pb.VehicleSpeed, pb.AebState, pb.BrakeRequest, pb.DetectorResult,
     pb.GateDecision, pb.GroundTruthLabel, pb.RecorderStatus, pb.CompressedImage,
     pb.ImageAnnotations),
    key=lambda c: c.DESCRIPTOR.full_name,
)  # fmt: skip


def _valid_payloads() -> list[bytes]:
    return [w.message.SerializeToString() for w in one_of_each()]


def proto_inputs() -> st.SearchStrategy[tuple[int, bytes]]:
    """A message class and bytes: random, or a real message's bytes with some overwritten."""
    payloads = _valid_payloads()
    edited = st.builds(
        _mutate,
        st.sampled_from(payloads),
        st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), max_size=4),
        st.none() | st.integers(0, 400),
    )
    return st.tuples(st.integers(0, len(_CLASSES) - 1), st.one_of(st.binary(max_size=200), edited))


def _raw_recording(cls: type[pb.ProtoMessage], payload: bytes) -> bytes:
    """A recording with one message of ``cls``'s schema whose bytes are ``payload``."""
    buf = io.BytesIO()
    writer = McapWriter(buf)
    writer.start(profile="", library="fuzz")
    schema = writer.register_schema(
        name=cls.DESCRIPTOR.full_name, encoding="protobuf", data=pb.file_descriptor_set(cls)
    )
    channel = writer.register_channel(topic="/fuzz", message_encoding="protobuf", schema_id=schema)
    writer.add_message(channel_id=channel, log_time=1, data=payload, publish_time=1)
    writer.finish()
    return buf.getvalue()


def proto_target(case: tuple[int, bytes]) -> str:
    """Decode a message through the recording reader, and a detector result as replay does."""
    index, data = case
    reader = RecordingReader(io.BytesIO(_raw_recording(_CLASSES[index], data)))
    try:
        for recorded in reader.messages():
            if isinstance(recorded.message, pb.DetectorResult):
                detector_result_from_proto(recorded.message)
    except ZsdError as err:
        return _one_line(err)
    return "ok"


# --- CAN log readers and decoders -------------------------------------------------------

_SUFFIXES = (".log", ".asc", ".trc", ".csv", ".blf")


@cache
def _sample_logs() -> dict[str, bytes]:
    frames = [
        can.Message(timestamp=1_700_000_000 + k * 0.01, arbitration_id=0x18FEF100 + k % 3,
                    is_extended_id=True, data=bytes([k % 256] * 8))
        for k in range(12)
    ] + [can.Message(timestamp=1_700_000_001, arbitration_id=0x123, is_extended_id=False,
                     data=b"\x01\x02")]  # fmt: skip
    out = {}
    with tempfile.TemporaryDirectory() as folder:
        for suffix in _SUFFIXES:
            path = Path(folder) / f"sample{suffix}"
            with can.Logger(str(path)) as log:
                for msg in frames:
                    log.on_message_received(msg)
            out[suffix] = path.read_bytes()
    return out


def can_log_inputs() -> st.SearchStrategy[tuple[str, bytes, bool]]:
    """A log format, its bytes (a real log edited, or random) and whether to read strictly."""
    samples = _sample_logs()

    def edited(suffix: str) -> st.SearchStrategy[bytes]:
        data = samples[suffix]
        return st.builds(
            _mutate,
            st.just(data),
            st.lists(st.tuples(st.integers(0, len(data) - 1), st.integers(0, 255)), max_size=5),
            st.none() | st.integers(0, len(data)),
        )

    return st.sampled_from(_SUFFIXES).flatmap(
        lambda suffix: st.tuples(
            st.just(suffix),
            st.one_of(edited(suffix), edited(suffix), st.binary(max_size=300)),
            st.booleans(),
        )
    )


def can_log_target(case: tuple[str, bytes, bool]) -> str:
    """Read the log through ``read_log`` and decode every frame it gives."""
    suffix, data, strict = case
    decoder = CanDecoder()
    fd, name = tempfile.mkstemp(suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
        skipped = None if strict else SkippedFrames()
        try:
            for msg in read_log(name, skipped=skipped):
                decoder.decode(msg)
        except ZsdError as err:
            return _one_line(err)
        if skipped is not None and skipped.count:
            return "skipped"
        return "ok"
    finally:
        os.unlink(name)


def frame_inputs() -> st.SearchStrategy[can.Message]:
    """Frames with any id, flags, length and timestamp, impossible ones included."""
    known = st.sampled_from([0x18FEF100, 0x0CFEF100, 0x0CF02F2A, 0x0C04000B, 0x7E8, 0x18DAF100])
    return st.builds(
        can.Message,
        timestamp=st.floats(allow_nan=True, allow_infinity=True) | st.floats(0, 2e9),
        arbitration_id=known | known.map(lambda i: i | 1 << 33) | st.integers(0, 2**40),
        is_extended_id=st.booleans(),
        is_remote_frame=st.booleans() | st.just(False),
        is_error_frame=st.booleans() | st.just(False),
        is_fd=st.booleans(),
        data=st.binary(min_size=8, max_size=8) | st.binary(max_size=80),
    )


def frame_target(msg: can.Message) -> str:
    """Decode one frame; an impossible one must decode into nothing."""
    from zsd_replay.vehicle.frame_check import frame_problem

    records = CanDecoder().decode(msg)
    if frame_problem(msg) is not None and records:
        raise AssertionError(f"an impossible frame was decoded: {msg!r} -> {records!r}")
    return "decoded" if records else "nothing"


# --- configuration ------------------------------------------------------------------------


@cache
def _default_toml() -> bytes:
    return profile_path("default").read_bytes()


def config_inputs() -> st.SearchStrategy[bytes]:
    """The default profile with bytes overwritten or lines dropped, or random text and bytes."""
    base = _default_toml()
    edited = st.builds(
        _mutate,
        st.just(base),
        st.lists(st.tuples(st.integers(0, len(base) - 1), st.integers(0, 255)), max_size=4),
        st.none() | st.integers(0, len(base)),
    )
    lines = base.decode().splitlines()
    dropped = st.lists(st.integers(0, len(lines) - 1), max_size=5).map(
        lambda drop: "\n".join(line for i, line in enumerate(lines) if i not in drop).encode()
    )
    return st.one_of(
        edited, dropped, st.text(max_size=200).map(str.encode), st.binary(max_size=100)
    )


def config_target(data: bytes) -> str:
    """Parse the text, then load the same bytes from a file."""
    try:
        parse_config(data.decode("utf-8", errors="replace"))
    except ZsdError as err:
        _one_line(err)
    fd, name = tempfile.mkstemp(suffix=".toml")
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
        load_config(Path(name))
    except ZsdError as err:
        return _one_line(err)
    finally:
        os.unlink(name)
    return "ok"


Target = tuple[Callable[[], st.SearchStrategy[Any]], Callable[[Any], str]]

TARGETS: dict[str, Target] = {
    "mcap reader + recover": (mcap_inputs, mcap_target),
    "protobuf decoding": (proto_inputs, proto_target),
    "CAN log readers": (can_log_inputs, can_log_target),
    "CAN decoders": (frame_inputs, frame_target),
    "config loader": (config_inputs, config_target),
}
"""Name to (strategy factory, target)."""
