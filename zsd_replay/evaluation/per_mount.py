"""Scoring each camera mount with its own vehicle file: one ``eval`` column, many configs.

A vehicle calibrated on its own drive (``calibrate``) runs its own detector settings; a
set that mixes mounts (the world set) is scored fairly only when each clip runs with the
file of its mount. :class:`PerMount` is that column: the clip's mount (from its simulator
truth, ``recorded`` for real footage) picks the configuration, and a mount without a
file runs ``fallback`` (the ``default`` profile on the command line). The gate runs with
the vehicle file's ``[gate]`` too, so the gate's table is the one that vehicle would see.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from zsd_replay.config import DetectorConfig
from zsd_replay.errors import ConfigError
from zsd_replay.gate import GateConfig

__all__ = ["MOUNT_NAMES", "PerMount", "parse_vehicle_for"]

MOUNT_NAMES = ("blind_spot", "side", "forward", "rear", "recorded")
"""The mounts a recording can carry (``recorded``: real footage, no simulator truth)."""


@dataclass(frozen=True, slots=True)
class PerMount:
    """An eval column whose configuration is chosen by each recording's camera mount."""

    name: str
    fallback: DetectorConfig
    configs: Mapping[str, DetectorConfig] = field(default_factory=dict)
    gates: Mapping[str, GateConfig] = field(default_factory=dict)

    def for_mount(self, mount: str) -> DetectorConfig:
        """The configuration a recording of ``mount`` runs with."""
        return self.configs.get(mount, self.fallback)

    def gate_for(self, mount: str) -> GateConfig | None:
        """The gate a recording of ``mount`` runs with (None: the default gate)."""
        return self.gates.get(mount)


def parse_vehicle_for(items: tuple[str, ...]) -> dict[str, Path]:
    """``MOUNT=FILE`` items as {mount: path}; a bad item or a mount given twice is refused."""
    out: dict[str, Path] = {}
    for item in items:
        mount, sep, path = item.partition("=")
        mount = mount.strip()
        if not sep or not path.strip():
            raise ConfigError(f"--vehicle-for {item!r}: want MOUNT=VEHICLE.toml")
        if mount not in MOUNT_NAMES:
            raise ConfigError(
                f"--vehicle-for {item!r}: unknown mount (known: {', '.join(MOUNT_NAMES)})"
            )
        if mount in out:
            raise ConfigError(f"--vehicle-for: mount {mount} given twice")
        out[mount] = Path(path.strip())
    return out
