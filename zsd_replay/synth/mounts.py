"""Where the simulated camera sits on the truck and what of the truck it sees.

World frame as in :mod:`zsd_replay.synth.scene`: X along the road (the truck's heading), Y
across it to the truck's left, Z up. The blind-spot camera (the default, rendered by
:class:`~zsd_replay.synth.scene.GroundScene` exactly as before) looks left and down at the
ground; the others look out near the horizon, so they see the sky, the roadside at every
depth and, fixed in the image, parts of the truck itself.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from zsd_replay.errors import ConfigError

__all__ = ["MOUNTS", "Mount", "MountSpec", "mount_spec", "parse_mount"]


class Mount(str, enum.Enum):
    """A camera mount's name."""

    BLIND_SPOT = "blind_spot"
    SIDE = "side"
    FORWARD = "forward"
    REAR = "rear"


@dataclass(frozen=True, slots=True)
class MountSpec:
    """Pose and lens of a mount, and the truck parts fixed in its image.

    ``heading_deg`` is the optical axis' direction on the ground, counter-clockwise from +X
    (90: the truck's left side, 0: ahead, 180: behind). ``hood`` and ``visor`` are the
    shares of the image height that the truck's hood (or rear bumper) covers at the bottom
    and a sun visor at the top. ``exposure_ms`` (motion blur) and ``readout_ms`` (rolling
    shutter, top row to bottom row) are the sensor's.
    """

    mount: Mount
    heading_deg: float
    height_m: float
    pitch_deg: float  # down from the horizon
    hfov_deg: float
    x_m: float  # camera position along the truck, from the reference point
    y_m: float  # camera position across the truck (left +)
    hood: float = 0.0
    visor: float = 0.0
    exposure_ms: float = 0.0
    readout_ms: float = 0.0

    @property
    def heading(self) -> tuple[float, float]:
        """The optical axis' unit direction on the ground, ``(X, Y)``."""
        a = math.radians(self.heading_deg)
        return (math.cos(a), math.sin(a))


MOUNTS: dict[Mount, MountSpec] = {
    # Rendered by GroundScene from CameraSpec(); these numbers only describe it.
    Mount.BLIND_SPOT: MountSpec(Mount.BLIND_SPOT, 90.0, 2.0, 42.0, 60.0, 0.0, 0.0),
    # A mirror-arm camera looking out of the left side, a little down.
    Mount.SIDE: MountSpec(
        Mount.SIDE, 90.0, 2.2, 6.0, 70.0, 0.0, 1.3, exposure_ms=6.0, readout_ms=24.0
    ),
    # A dashcam behind the windscreen: the hood at the bottom, a sun visor at the top.
    Mount.FORWARD: MountSpec(
        Mount.FORWARD,
        0.0,
        2.4,
        4.0,
        70.0,
        1.0,
        0.3,
        hood=0.16,
        visor=0.09,
        exposure_ms=6.0,
        readout_ms=28.0,
    ),
    # A reversing camera high on the back of the body, the bumper in the bottom rows.
    Mount.REAR: MountSpec(
        Mount.REAR, 180.0, 2.8, 22.0, 90.0, -9.0, 0.0, hood=0.08, exposure_ms=8.0, readout_ms=30.0
    ),
}
"""Every mount's pose, lens and the truck parts it sees."""


def parse_mount(name: str | Mount) -> Mount:
    """Return the mount of ``name``; ``ConfigError`` naming the known ones otherwise."""
    try:
        return Mount(name)
    except ValueError as err:
        known = ", ".join(repr(m.value) for m in Mount)
        raise ConfigError(f"mount {name!r} is unknown: expected one of {known}") from err


def mount_spec(mount: str | Mount) -> MountSpec:
    """The pose and lens of ``mount``."""
    return MOUNTS[parse_mount(mount)]
