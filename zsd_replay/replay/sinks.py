"""Where replayed results go: a results MCAP file and JSON lines."""

from __future__ import annotations

import json
from typing import BinaryIO, TextIO

from zsd_replay.gate import GateAction, GateDecision
from zsd_replay.recording import RecordedMessage, RecordingMetadata, RecordingWriter
from zsd_replay.recording import messages as pb
from zsd_replay.recording import topics as t
from zsd_replay.recording.convert import detector_result_to_proto, motion_state_to_proto
from zsd_replay.replay.annotations import encode_result_annotations
from zsd_replay.replay.engine import FrameStep

__all__ = ["OUTPUT_TOPICS", "JsonlSink", "ResultsMcapSink", "gate_decision_to_proto"]

OUTPUT_TOPICS = frozenset({t.DETECTOR_RESULT, t.CAMERA_ANNOTATIONS, t.GATE_DECISION})
"""Topics a replay writes; copied inputs on these topics are left out so none is doubled."""


def gate_decision_to_proto(
    decision: GateDecision, *, accel_demand_mps2: float = 0.0
) -> pb.GateDecision:
    """The ``zsd.GateDecision`` message of a gate decision."""
    action = (
        pb.GateDecision.ACTION_SUPPRESS
        if decision.action is GateAction.SUPPRESS
        else pb.GateDecision.ACTION_PASS
    )
    state = decision.detector_state
    return pb.GateDecision(
        timestamp=decision.log_time,
        request_log_time=decision.log_time,
        action=action,
        reason=decision.reason.value,
        detector_state=(
            motion_state_to_proto(state)
            if state is not None
            else pb.MotionState.MOTION_STATE_UNSPECIFIED
        ),
        detector_log_time=decision.result_log_time or 0,
        can_speed_kmh=decision.can_speed_kmh or 0.0,
        can_speed_valid=decision.can_speed_kmh is not None,
        accel_demand_mps2=accel_demand_mps2,
    )


class ResultsMcapSink:
    """Writes results, overlays and gate decisions (and optionally the inputs) to MCAP."""

    def __init__(
        self,
        stream: BinaryIO,
        *,
        metadata: RecordingMetadata,
        config_toml: str,
        annotations: bool = True,
        copy_inputs: bool = False,
    ) -> None:
        self._writer = RecordingWriter(stream, metadata=metadata, config_toml=config_toml)
        self._annotations = annotations
        self._copy_inputs = copy_inputs

    def message(self, msg: RecordedMessage) -> None:
        """An input message: copied when asked (camera frames come through ``frame``)."""
        if self._copy_inputs and msg.topic not in OUTPUT_TOPICS:
            self._writer.write(
                msg.topic, msg.message, log_time=msg.log_time, publish_time=msg.publish_time
            )

    def frame(self, step: FrameStep, camera_topic: str) -> None:
        """A replayed frame: its result, its overlay and, when copying, the image itself."""
        if self._copy_inputs:
            self._writer.write_image(
                step.jpeg,
                log_time=step.log_time,
                publish_time=step.publish_time,
                topic=camera_topic,
                image_format=step.image_format,
            )
        proto = detector_result_to_proto(step.result, timestamp=step.publish_time)
        self._writer.write(
            t.DETECTOR_RESULT, proto, log_time=step.log_time, publish_time=step.publish_time
        )
        if self._annotations:
            self._writer.write_encoded(
                t.CAMERA_ANNOTATIONS,
                pb.ImageAnnotations,
                encode_result_annotations(step.result, timestamp=step.publish_time),
                log_time=step.log_time,
                publish_time=step.publish_time,
            )

    def gate(self, decision: GateDecision, *, accel_demand_mps2: float = 0.0) -> None:
        """A gate decision for a brake request."""
        proto = gate_decision_to_proto(decision, accel_demand_mps2=accel_demand_mps2)
        self._writer.write_gate_decision(proto, log_time=decision.log_time)

    def close(self) -> None:
        """Write the summary and footer."""
        self._writer.finish()


class JsonlSink:
    """One JSON object per frame (the detector result's JSON form)."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def frame(self, step: FrameStep) -> None:
        """Write the frame's result as one line."""
        self._stream.write(json.dumps(step.result.to_json(), separators=(",", ":")) + "\n")
