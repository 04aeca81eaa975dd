"""A truck's own parts laid over real footage: a sun visor, a hood, burned-in text, a pillar.

They stand still in the image whatever the camera does, as the parts of the vehicle the
camera is fixed to do. Laid over a real drive they give footage in which the scene moves
and most of the tracked features do not: the case ``calibrate``'s mask exists for, on
real images rather than the simulator's.
"""

from __future__ import annotations

import subprocess
from collections.abc import Iterable, Iterator
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

__all__ = ["ALL_PARTS", "PARTS", "lay_parts", "read_video", "write_h264"]

U8Array = npt.NDArray[np.uint8]
BoolArray = npt.NDArray[np.bool_]

PARTS = ("visor", "hood", "osd")
"""What :func:`lay_parts` lays over the frames unless told."""

ALL_PARTS = (*PARTS, "pillar")
"""What :func:`lay_parts` can lay over the frames."""


def _texture(height: int, width: int, std: float, seed: int) -> npt.NDArray[np.float32]:
    """A still grain (fabric, paint) of about ``std`` grey levels, blurred to 2 px."""
    rng = np.random.default_rng(seed)
    grain = rng.normal(0.0, 1.0, (height, width)).astype(np.float32)
    grain = np.asarray(cv2.GaussianBlur(grain, (0, 0), 2.0), np.float32)
    return np.asarray(grain * (std / max(float(grain.std()), 1e-6)), np.float32)


def lay_parts(
    frames: Iterable[U8Array],
    parts: Iterable[str] = PARTS,
    *,
    fps: float = 25.0,
    texture_std: float = 1.7,
    seed: int = 7,
    visor_share: float = 0.18,
    hood_share: float = 0.22,
    pillar_share: float = 0.2,
) -> Iterator[U8Array]:
    """The BGR ``frames`` with ``parts`` laid over them, fixed in the image.

    ``visor``: the top ``visor_share`` of the image (18 %; a curved lower edge), dark with
    a grain of ``texture_std`` grey levels. ``hood``: the bottom ``hood_share`` (22 %), grey
    with 1.5 times that grain and a bright reflection along its edge. ``osd``: a clock
    that ticks each second, a camera label and a speed, in white (below the visor, above
    the hood). ``pillar``: an A-pillar down the left, ``pillar_share`` of the width at the
    top (20 %) and 5 % more at the bottom, near black with the visor's grain; laid under
    the visor and the hood. The same frames, parts and seed give the same pixels.
    """
    want = set(parts)
    unknown = want - set(ALL_PARTS)
    if unknown:
        raise ValueError(f"unknown parts {sorted(unknown)}; choose from {', '.join(ALL_PARTS)}")
    size: tuple[int, int] | None = None
    visor: BoolArray = np.zeros((0, 0), np.bool_)
    visor_level: npt.NDArray[np.float32] = np.zeros(0, np.float32)
    hood: npt.NDArray[np.float32] = np.zeros((0, 0), np.float32)
    pillar: BoolArray = np.zeros((0, 0), np.bool_)
    pillar_level: npt.NDArray[np.float32] = np.zeros(0, np.float32)
    for i, frame in enumerate(frames):
        h, w = frame.shape[:2]
        if size != (h, w):
            # The parts are fixed in the image: drawn once per frame size.
            size = (h, w)
            grain = _texture(h, w, texture_std, seed)
            yy, xx = np.mgrid[0:h, 0:w]
            visor = yy < visor_share * h + 0.04 * h * np.cos((xx - w / 2) / w * 3.0)
            visor_level = 50.0 + grain[visor]
            hood = 90.0 + 1.5 * grain[int((1.0 - hood_share) * h) :]
            hood[: max(1, int(0.03 * h))] += 60.0
            pillar = xx < pillar_share * w + 0.05 * w * (yy / h)
            pillar_level = 35.0 + grain[pillar]
        g = frame.astype(np.float32)
        if "pillar" in want:
            g[pillar] = pillar_level[:, None]
        if "visor" in want:
            g[visor] = visor_level[:, None]
        if "hood" in want:
            g[h - hood.shape[0] :] = hood[..., None]
        out = np.clip(g, 0, 255).astype(np.uint8)
        if "osd" in want:
            t = int(i / fps)
            scale = 0.9 * w / 1280
            # The text sits just below the visor and just above the hood (1e-6: the same row
            # whatever the rounding of the sum).
            top = int((visor_share + 0.07) * h + 1e-6) if "visor" in want else int(0.06 * h)
            speed_y = int((0.96 - hood_share) * h + 1e-6) if "hood" in want else int(0.74 * h)
            clock = f"2026-12-15 08:{t // 60:02d}:{t % 60:02d}  CAM2  TRUCK 4711"
            font = cv2.FONT_HERSHEY_SIMPLEX
            white = (255, 255, 255)
            cv2.putText(out, clock, (int(0.03 * w), top), font, scale, white, 2, cv2.LINE_AA)
            cv2.putText(
                out, "52 km/h  GPS", (int(0.75 * w), speed_y), font, scale, white, 2,
                cv2.LINE_AA,
            )  # fmt: skip
        yield out


def read_video(path: Path) -> tuple[list[U8Array], float]:
    """Every BGR frame of the video at ``path``, and its frame rate (25 when it says none)."""
    cap = cv2.VideoCapture(str(path))
    fps = float(cap.get(cv2.CAP_PROP_FPS)) or 25.0
    frames: list[U8Array] = []
    while (got := cap.read())[0]:
        frames.append(np.asarray(got[1], np.uint8))
    cap.release()
    return frames, fps


def write_h264(
    frames: Iterable[U8Array], path: Path, *, size: tuple[int, int], fps: float, crf: int = 23
) -> None:
    """Encode BGR ``frames`` of ``size`` (width, height) to H.264 at ``path`` by ffmpeg.

    A failed encode is a ``subprocess.CalledProcessError``.
    """
    w, h = size
    enc = subprocess.Popen(
        ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "bgr24",
         "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-c:v", "libx264",
         "-pix_fmt", "yuv420p", "-crf", str(crf), str(path)],
        stdin=subprocess.PIPE,
    )  # fmt: skip
    assert enc.stdin is not None
    for frame in frames:
        enc.stdin.write(np.ascontiguousarray(frame).tobytes())
    enc.stdin.close()
    if enc.wait() != 0:
        raise subprocess.CalledProcessError(enc.returncode, "ffmpeg")
