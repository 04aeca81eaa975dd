"""A vehicle's configuration file: its detector profile and calibration, and its AEB gate.

One TOML file per vehicle, the one place where what differs between trucks is written::

    [vehicle]
    name = "truck-042"
    profile = "default"            # a shipped profile, or: config = "my-detector.toml"

    [gate]                         # GateConfig, times in milliseconds
    has_can_speed = true           # false only for a vehicle with no CAN speed at all
    max_can_speed_kmh = 10.0

    [detector.roi.profiles.default]  # overrides of the profile, merged key by key
    left = 0.20

Every key is checked: an unknown key, a value out of its physical range or a profile that
does not exist is one :class:`ConfigError` naming the file and the key, and nothing runs.
A missing ``[gate]`` table means the gate's defaults, which assume a CAN speed: a vehicle
without one must say so, because the camera then decides alone.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from zsd_replay.config import (
    PROFILES,
    DetectorConfig,
    config_from_table,
    profile_path,
    read_toml,
)
from zsd_replay.errors import ConfigError
from zsd_replay.gate.rule import GateConfig

__all__ = ["VehicleConfig", "gate_config_from_table", "load_vehicle", "parse_vehicle"]

_MS = 1_000_000
# The [gate] table's keys in milliseconds, and the GateConfig field each one sets.
_GATE_MS_KEYS = {
    "confirm_ms": "confirm_ns",
    "stale_ms": "stale_ns",
    "can_veto_ms": "can_veto_ns",
    "speed_stale_ms": "speed_stale_ns",
}
_GATE_PLAIN_KEYS = ("release_frames", "max_can_speed_kmh", "has_can_speed")
_VEHICLE_KEYS = ("name", "profile", "config")


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """What one vehicle runs: the detector configuration (with overrides) and the gate's."""

    name: str
    detector: DetectorConfig
    gate: GateConfig
    source: str  # the file it came from, for messages


def _merge(base: dict[str, Any], over: dict[str, Any], prefix: str) -> dict[str, Any]:
    """``base`` with ``over`` merged in key by key; a table may not replace a value or back."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        name = f"{prefix}.{key}"
        if isinstance(value, dict):
            below = out.get(key, {})
            if not isinstance(below, dict):
                raise ConfigError(f"{name}: is a value in the profile, not a table")
            out[key] = _merge(below, value, name)
        else:
            if isinstance(out.get(key), dict):
                raise ConfigError(f"{name}: is a table in the profile, not a value")
            out[key] = value
    return out


def gate_config_from_table(table: dict[str, Any]) -> GateConfig:
    """A ``[gate]`` table (times in ms) as a checked GateConfig; bad keys are ConfigErrors."""
    allowed = sorted((*_GATE_MS_KEYS, *_GATE_PLAIN_KEYS))
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key in _GATE_MS_KEYS:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"gate.{key} = {value!r}: want a number of milliseconds")
            ns = value * _MS
            if ns != ns or abs(ns) > 2**62:  # NaN or inf: out of every range
                raise ConfigError(f"gate.{key} = {value!r}: want a finite number of milliseconds")
            kwargs[_GATE_MS_KEYS[key]] = round(ns)
        elif key in _GATE_PLAIN_KEYS:
            kwargs[key] = value
        else:
            raise ConfigError(f"gate.{key}: unknown key (allowed: {', '.join(allowed)})")
    try:
        return GateConfig(**kwargs)
    except ConfigError as err:
        # GateConfig names its fields and ranges in ns; say them as the file does, in ms.
        text = str(err)
        for ms_key, ns_key in _GATE_MS_KEYS.items():
            if text.startswith(f"gate.{ns_key} = "):
                rest = re.sub(
                    r"\d+(?:\.\d+)?(?:e[+-]?\d+)?",
                    lambda m: f"{float(m.group()) / _MS:g}",
                    text.split(": ", 1)[1],
                )
                text = f"gate.{ms_key} = {table[ms_key]!r}: {rest} ms"
        raise ConfigError(text) from err


def parse_vehicle(table: dict[str, Any], *, source: str, base_dir: Path) -> VehicleConfig:
    """A vehicle file's table as a VehicleConfig; every problem names ``source`` and the key."""
    try:
        for key in table:
            if key not in ("vehicle", "gate", "detector"):
                raise ConfigError(f"{key}: unknown table (allowed: detector, gate, vehicle)")
        head = table.get("vehicle")
        if not isinstance(head, dict):
            raise ConfigError("[vehicle]: missing (it names the vehicle and its profile)")
        for key in head:
            if key not in _VEHICLE_KEYS:
                raise ConfigError(
                    f"vehicle.{key}: unknown key (allowed: {', '.join(_VEHICLE_KEYS)})"
                )
        name = head.get("name")
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"vehicle.name = {name!r}: want the vehicle's name")
        if "profile" in head and "config" in head:
            raise ConfigError("vehicle: give either profile or config, not both")
        if "config" in head:
            if not isinstance(head["config"], str):
                raise ConfigError(f"vehicle.config = {head['config']!r}: want a file path")
            base_path = base_dir / head["config"]
        else:
            profile = head.get("profile", "default")
            if profile not in PROFILES:
                raise ConfigError(
                    f"vehicle.profile = {profile!r}: unknown (known: {', '.join(PROFILES)})"
                )
            base_path = profile_path(profile)
        overrides = table.get("detector", {})
        if not isinstance(overrides, dict):
            raise ConfigError("detector: want a table of overrides")
        gate_table = table.get("gate", {})
        if not isinstance(gate_table, dict):
            raise ConfigError("gate: want a table")
        gate = gate_config_from_table(gate_table)
        merged = _merge(read_toml(base_path), overrides, "detector")
        detector = config_from_table(merged, source=f"[detector] over {base_path.name}")
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from err
    return VehicleConfig(name=name, detector=detector, gate=gate, source=source)


def load_vehicle(path: Path) -> VehicleConfig:
    """Read and check a vehicle's configuration file."""
    return parse_vehicle(read_toml(path), source=str(path), base_dir=path.parent)
