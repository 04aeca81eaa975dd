from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt
import pytest

from zsd_replay.errors import ConfigError
from zsd_replay.synth import Confounder, generate, parse_confounders

SIZE = (320, 256)


def gray(img: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]:
    return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(np.float32)


def frames(
    name: str, conf: tuple[str, ...], seconds: float = 1.0, seed: int = 0
) -> list[npt.NDArray[np.float32]]:
    rec = generate(name, seed=seed, seconds=seconds, size=SIZE, confounders=conf)
    return [gray(f.image) for f in rec.frames()]


def test_unknown_confounder_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="'fog'"):
        parse_confounders(["osd", "fog"])


def test_confounders_are_normalized_and_labelled() -> None:
    assert parse_confounders(["osd", "jpeg", "osd"]) == (Confounder.OSD, Confounder.JPEG)
    rec = generate("idle", seconds=0.4, size=SIZE, confounders=["jpeg", "osd"])
    assert rec.spec.confounders == (Confounder.OSD, Confounder.JPEG)
    assert rec.labels[0].confounders == (Confounder.OSD, Confounder.JPEG)


def test_osd_changes_pixels_in_its_box_every_frame() -> None:
    plain = frames("static", (), seconds=0.2)
    osd = frames("static", ("osd",), seconds=0.2)
    box = (slice(0, 20), slice(0, 200))
    assert np.abs(osd[0][box] - plain[0][box]).max() > 100  # the text is burned in
    assert np.abs(osd[1][box] - osd[0][box]).max() > 100  # the clock runs


def test_jpeg_differs_from_raw_and_is_blocky() -> None:
    raw = frames("static", (), seconds=0.2)[0]
    jpg = frames("static", ("jpeg",), seconds=0.2)[0]
    assert np.abs(raw - jpg).mean() > 1.0
    # Quality 20 loses fine detail: less high-frequency energy than the raw frame.
    lap = lambda im: float(np.abs(cv2.Laplacian(im, cv2.CV_32F)).mean())  # noqa: E731
    assert lap(jpg) < 0.8 * lap(raw)


def test_light_change_is_a_sudden_jump_in_brightness() -> None:
    rec = generate("idle", seed=0, seconds=2.0, size=SIZE, confounders=["light_change"])
    means = np.array([gray(f.image).mean() for f in rec.frames()])
    steps = np.abs(np.diff(means))
    jump = int(np.argmax(steps)) + 1
    assert steps.max() > 15.0
    assert np.median(steps) < 2.0
    active = [Confounder.LIGHT_CHANGE in lab.confounders for lab in rec.labels]
    assert active.index(True) == jump


def test_flicker_modulates_the_global_gain() -> None:
    plain = np.array([f.mean() for f in frames("static", (), seconds=2.0)])
    flick = np.array([f.mean() for f in frames("static", ("flicker",), seconds=2.0)])
    assert flick.std() > 5 * plain.std()


def test_night_is_dark_and_noisy() -> None:
    day = frames("static", (), seconds=0.2)
    night = frames("static", ("night",), seconds=0.2)
    assert night[0].mean() < 0.8 * day[0].mean()
    assert np.std(night[1] - night[0]) > 2.5 * np.std(day[1] - day[0])


def test_low_texture_has_little_gradient_energy() -> None:
    def energy(im: npt.NDArray[np.float32]) -> float:
        smooth = cv2.GaussianBlur(im, (0, 0), 1.5)  # below the sensor noise
        gx, gy = cv2.Sobel(smooth, cv2.CV_32F, 1, 0), cv2.Sobel(smooth, cv2.CV_32F, 0, 1)
        return float(np.mean(gx * gx + gy * gy))

    assert energy(frames("static", ("low_texture",), 0.2)[0]) < 0.1 * energy(
        frames("static", (), 0.2)[0]
    )


@pytest.mark.parametrize("name", ["pedestrians", "vehicles", "rain"])
def test_moving_confounders_change_a_region_of_a_standing_scene(name: str) -> None:
    plain = frames("static", (), seconds=0.4)
    conf = frames("static", (name,), seconds=0.4)
    changed = np.abs(conf[0] - plain[0]) > 12
    assert changed.mean() > 0.01
    # They move: the changed region differs between frames although the truck stands still.
    later = np.abs(conf[8] - plain[8]) > 12
    assert (changed ^ later).mean() > 0.005


def test_vehicle_label_is_active_only_while_the_car_is_in_view() -> None:
    rec = generate("static", seed=0, seconds=8.0, size=SIZE, fps=5.0, confounders=["vehicles"])
    active = [Confounder.VEHICLES in lab.confounders for lab in rec.labels]
    assert any(active) and not all(active)


def test_body_stays_still_in_the_image_while_the_truck_moves() -> None:
    imgs = frames("slow", ("body",), seconds=0.4, seed=1)
    plain = frames("slow", (), seconds=0.4, seed=1)
    body = (slice(int(0.75 * 256), 250), slice(2, int(0.09 * 320)))
    road = (slice(100, 200), slice(100, 250))
    assert np.abs(imgs[0][body] - plain[0][body]).mean() > 10  # it is drawn
    assert np.abs(imgs[5][body] - imgs[0][body]).mean() < 3.0  # only sensor noise changes
    assert np.abs(imgs[5][road] - imgs[0][road]).mean() > 8.0  # the road moves past


def test_every_confounder_alters_the_frames() -> None:
    base = frames("idle", (), seconds=0.4)
    for c in Confounder:
        if c is Confounder.LIGHT_CHANGE:
            continue  # its jump comes later in the clip (tested above)
        other = frames("idle", (c.value,), seconds=0.4)
        diffs = [np.abs(o - b) for o, b in zip(other, base, strict=True)]
        # Either a global change (gain, compression) or a strong local one (objects, text).
        assert any(d.mean() > 0.5 or (d > 12).mean() > 0.002 for d in diffs), c
