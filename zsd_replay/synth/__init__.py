"""Synthetic scenarios: a camera over a road plane, ground truth and vehicle signals, in memory."""

from zsd_replay.synth.can_model import (
    AebsSample,
    BrakeDemand,
    BrakeEvent,
    CanModelSpec,
    CanTrace,
    Dropout,
    Signal,
    SpeedSample,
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
    generate,
    generate_clip,
)
from zsd_replay.synth.confounders import Confounder, parse_confounders
from zsd_replay.synth.scenarios import SCENARIOS, MotionProfile, Scenario, scenario
from zsd_replay.synth.scene import CameraOffset, CameraSpec, GroundScene, ShakeModel, ShakeSpec
from zsd_replay.synth.texture import TextureStyle

__all__ = [
    "SCENARIOS",
    "AebsSample",
    "BrakeDemand",
    "BrakeEvent",
    "CameraOffset",
    "CameraSpec",
    "CanModelSpec",
    "CanTrace",
    "ClipSpec",
    "Confounder",
    "Dropout",
    "FrameLabel",
    "GroundScene",
    "MotionProfile",
    "Scenario",
    "ShakeModel",
    "ShakeSpec",
    "Signal",
    "SpeedSample",
    "SpeedSource",
    "SynthFrame",
    "SynthRecording",
    "TextureStyle",
    "XbrSample",
    "benchmark_set",
    "generate",
    "generate_clip",
    "parse_confounders",
    "scenario",
    "simulate_can",
]
