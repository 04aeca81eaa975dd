"""The viewer draws the vehicle's mask (``RoiProfile.mask``) over the camera image."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tests.desk_data import invoke
from tests.framegen import clip
from tests.recgen import write_recording
from tests.recording.test_recover import rerun_env  # noqa: F401  (fixture)
from tests.test_viewer import _rerun_home
from zsd_replay import viewer


def test_view_draws_the_vehicle_s_mask_in_frame_pixels(
    tmp_path: Path,
    rerun_env: dict[str, str],  # noqa: F811
) -> None:
    from rerun.chunk import RrdReader

    rec = write_recording(tmp_path / "r.mcap", clip(lambda i: (1.0 * i, 0.0), frames=8))
    vehicle = tmp_path / "truck.toml"
    vehicle.write_text(
        '[vehicle]\nname = "t"\n\n[detector.roi.profiles.default]\n'
        "mask = [[0.0, 0.75, 0.5, 1.0]]\n",
        encoding="utf-8",
    )
    rrd = tmp_path / "r.rrd"
    with _rerun_home(rerun_env):
        out = invoke("view", str(rec), "--vehicle", str(vehicle), "--save", str(rrd))
    assert out.exit_code == 0, out.output
    boxes = []
    for chunk in RrdReader(rrd).stream():
        if chunk.entity_path == f"/{viewer.MASK}" and not chunk.is_static:
            boxes += chunk.to_record_batch().to_pydict().get("Boxes2D:half_sizes", [])
    # logged once (the mask does not change), a box 176 x 72 px of the 352 x 288 frame
    assert len(boxes) == 1
    assert np.allclose(np.array(boxes[0]) * 2, [[176.0, 72.0]])
