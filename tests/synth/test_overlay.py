"""A truck's parts laid over footage (synth/overlay.py): fixed in the image, where asked."""

from __future__ import annotations

import numpy as np
import pytest

from zsd_replay.synth.overlay import ALL_PARTS, PARTS, lay_parts

H, W = 90, 160


def _frames(n: int = 2) -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    return [rng.integers(0, 256, (H, W, 3), dtype=np.uint8) for _ in range(n)]


def test_a_pillar_runs_down_the_left_fixed_in_the_image() -> None:
    frames = _frames()
    a, b = lay_parts(frames, ("pillar",), pillar_share=0.2)
    # 20 % of the width at the top, 25 % at the bottom; the same pixels on every frame
    assert (a[:, :30] == b[:, :30]).all()
    assert (a[0, :32] == b[0, :32]).all() and (a[0, 33:] == frames[0][0, 33:]).all()
    assert (a[-1, :39] == b[-1, :39]).all() and (a[-1, 41:] == frames[0][-1, 41:]).all()
    assert a[:, :30].mean() < 60  # near black


def test_the_default_parts_are_the_visor_the_hood_and_the_text_without_the_pillar() -> None:
    assert PARTS == ("visor", "hood", "osd") and set(ALL_PARTS) == {*PARTS, "pillar"}
    frames = _frames()
    a, _ = lay_parts(frames)
    middle = H // 2
    assert (a[middle, :20] == frames[0][middle, :20]).all()  # no pillar unless asked


def test_an_unknown_part_is_refused_naming_the_parts_there_are() -> None:
    with pytest.raises(ValueError, match="pillar"):
        list(lay_parts(_frames(), ("mirror",)))
