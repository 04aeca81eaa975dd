"""Synthetic scenarios: a camera over a road plane, ground truth and vehicle signals, in memory."""

from zsd_replay.synth.can_model import (
    AebsMessage,
    BrakeDemand,
    BrakeEvent,
    CanModelSpec,
    CanTrace,
    Dropout,
    Signal,
    SpeedMessage,
    SpeedSource,
    XbrSample,
    simulate_can,
)
from zsd_replay.synth.clip import (
    ClipSpec,
    FrameLabel,
    SynthFrame,
    SynthRecording,
    benchmark_set,
    fault_set,
    generate,
    generate_clip,
)
from zsd_replay.synth.confounders import (
    CAMERA_FAULTS,
    CAN_FAULTS,
    Confounder,
    Fault,
    parse_confounders,
    parse_faults,
)
from zsd_replay.synth.scenarios import SCENARIOS, MotionProfile, Scenario, scenario
from zsd_replay.synth.scene import CameraOffset, CameraSpec, GroundScene, ShakeModel, ShakeSpec
from zsd_replay.synth.texture import TextureStyle

__all__ = [
    "CAMERA_FAULTS",
    "CAN_FAULTS",
    "SCENARIOS",
    "AebsMessage",
    "BrakeDemand",
    "BrakeEvent",
    "CameraOffset",
    "CameraSpec",
    "CanModelSpec",
    "CanTrace",
    "ClipSpec",
    "Confounder",
    "Dropout",
    "Fault",
    "FrameLabel",
    "GroundScene",
    "MotionProfile",
    "Scenario",
    "ShakeModel",
    "ShakeSpec",
    "Signal",
    "SpeedMessage",
    "SpeedSource",
    "SynthFrame",
    "SynthRecording",
    "TextureStyle",
    "XbrSample",
    "benchmark_set",
    "fault_set",
    "generate",
    "generate_clip",
    "parse_confounders",
    "parse_faults",
    "scenario",
    "simulate_can",
]
