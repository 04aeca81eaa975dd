"""A recorder against a real UDP video stream (ffmpeg) and a simulated ECU on a virtual bus."""

from __future__ import annotations

import socket
import subprocess
from pathlib import Path

from tests.recorder.conftest import FFMPEG, Running, raw_in_write_order, read_all
from tests.streams import free_udp_port
from zsd_replay.recorder import CvCamera, Recorder, RecorderConfig
from zsd_replay.recording import messages as pb
from zsd_replay.recording import topics
from zsd_replay.vehicle import SimulatedTruckEcu

SECONDS, FPS = 3, 25


def _speed(t: float) -> float:
    return 20.0 + 10.0 * t


def test_udp_stream_and_simulated_ecu_on_one_clock(tmp_path: Path, buses) -> None:
    rec_bus, ecu_bus = buses
    port = free_udp_port()
    url = f"udp://127.0.0.1:{port}?overrun_nonfatal=1&fifo_size=5000000"
    cfg = RecorderConfig(tmp_path / "out", vehicle_id="truck-1", obd_poll_hz=10)
    opened: list[CvCamera] = []

    def open_camera() -> CvCamera:
        # The first open waits for ffmpeg to start; reopens after the end give up quickly.
        camera = CvCamera(url, open_timeout_s=1.0 if opened else 10.0, read_timeout_s=1.0)
        opened.append(camera)
        return camera

    recorder = Recorder(cfg, camera=open_camera, bus=rec_bus)
    running = Running(recorder)
    sender = subprocess.Popen(
        [FFMPEG, "-loglevel", "error", "-re", "-f", "lavfi", "-i",
         f"testsrc2=size=320x240:rate={FPS}", "-t", str(SECONDS), "-c:v", "mpeg1video",
         "-f", "mpegts", f"udp://127.0.0.1:{port}?pkt_size=1316"],
    )  # fmt: skip
    ecu = SimulatedTruckEcu(ecu_bus, _speed)
    try:
        running.wait_for(lambda: recorder.stats().frames_captured > 0)
        ecu.start()
        assert sender.wait(30) == 0
        running.wait_for(lambda: recorder.stats().camera_losses > 0)
    finally:
        ecu.stop()
        sender.kill()
    result = running.stop()

    assert len(result.segments) == 1 and not list((tmp_path / "out").glob("*.open"))
    path = result.segments[0]
    messages = read_all(path)
    by_topic: dict[str, list] = {}
    for m in messages:
        by_topic.setdefault(m.topic, []).append(m)
    images = by_topic[topics.CAMERA_IMAGE]
    assert SECONDS * FPS // 2 <= len(images) <= SECONDS * FPS
    assert result.stats.frames_recorded == len(images) and result.stats.frames_dropped == 0
    # The stream's presentation times, frame after frame.
    pts = [m.publish_time for m in images]
    assert pts == sorted(pts) and len(set(pts)) == len(pts)

    speeds = by_topic[topics.VEHICLE_SPEED]
    ccvs1 = [m.message for m in speeds if m.message.source == pb.SpeedSource.SPEED_SOURCE_CCVS1]
    sent = ecu.stats
    assert len(ccvs1) == sent.ccvs1
    expected = [round(ecu.wheel_speed_kmh(k * 0.020) * 256) / 256 for k in range(sent.ccvs1)]
    assert [s.speed_kmh for s in ccvs1] == expected
    obd = [m.message for m in speeds if m.message.source == pb.SpeedSource.SPEED_SOURCE_OBD2]
    assert len(obd) == sent.obd_answers > 0
    values = [s.speed_kmh for s in obd]
    assert values == sorted(values) and all(v == int(v) for v in values)
    assert values[0] >= 20 and values[-1] <= _speed(SECONDS + 2)
    requests = [m for m in by_topic[topics.CAN_RAW] if m.message.direction == 2]
    assert (
        len(requests) == result.stats.can_sent > 0 and requests[0].message.arbitration_id == 0x7DF
    )
    assert len(by_topic[topics.AEB_STATE]) == sent.aebs1

    # One clock: camera and CAN interleave in one span, each topic in order as written.
    cam = [m.log_time for m in images]
    can_times = [m.log_time for m in by_topic[topics.CAN_RAW]]
    assert min(can_times) < max(cam) and min(cam) < max(can_times)
    assert sum(1 for t in can_times if min(cam) <= t <= max(cam)) > len(can_times) // 2
    for topic, raws in raw_in_write_order(path).items():
        times = [r.log_time for r in raws]
        assert times == sorted(times), topic
    kinds = [m.message.kind for m in by_topic[topics.RECORDER_STATUS]]
    assert kinds[0] == pb.RecorderStatus.KIND_STARTED
    assert kinds[-1] == pb.RecorderStatus.KIND_STOPPED
    assert pb.RecorderStatus.KIND_CAMERA_LOST in kinds  # the stream ended before the stop


def test_can_silence_and_recovery_are_recorded(tmp_path: Path, buses) -> None:
    import can

    from tests.recorder.conftest import GeneratedCamera

    rec_bus, other = buses
    cfg = RecorderConfig(tmp_path, can_silence_s=0.3)
    recorder = Recorder(cfg, camera=GeneratedCamera, bus=rec_bus)
    running = Running(recorder)
    running.wait_for(lambda: recorder.stats().frames_captured > 10)  # > 0.5 s without CAN
    other.send(can.Message(arbitration_id=0x10, is_extended_id=False, data=b"\x00"))
    running.wait_for(lambda: recorder.stats().can_received == 1)
    result = running.stop()
    kinds = [
        m.message.kind for m in read_all(result.segments[0]) if m.topic == topics.RECORDER_STATUS
    ]
    silent, back = pb.RecorderStatus.KIND_CAN_SILENT, pb.RecorderStatus.KIND_CAN_RECOVERED
    assert silent in kinds and back in kinds and kinds.index(silent) < kinds.index(back)


def _mjpeg_server(frames: list[bytes]) -> tuple[socket.socket, int]:
    """A multipart MJPEG stream on 127.0.0.1 of ``frames`` at 25 fps, over and over."""
    import threading
    import time

    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", 0))
    server.listen(2)

    def serve(conn: socket.socket) -> None:
        try:
            conn.recv(65536)
            conn.sendall(
                b"HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace;boundary=f\r\n\r\n"
            )
            start = time.monotonic()
            for i in range(10_000):
                data = frames[i % len(frames)]
                head = b"--f\r\nContent-Type: image/jpeg\r\nContent-Length: %d\r\n\r\n" % len(data)
                conn.sendall(head + data + b"\r\n")
                time.sleep(max(0.0, start + (i + 1) / 25 - time.monotonic()))
        except OSError:
            pass
        finally:
            conn.close()

    def accept() -> None:
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            threading.Thread(target=serve, args=(conn,), daemon=True).start()

    threading.Thread(target=accept, daemon=True).start()
    return server, int(server.getsockname()[1])


def test_a_corrupt_frame_in_an_mjpeg_stream_is_a_bad_frame_not_a_lost_camera() -> None:
    # Every 10th frame is random bytes. It was read as the camera lost: a reconnect each
    # time (1 s of video with a slow server). Now it is a frame, kept as it came.
    import cv2
    import numpy as np

    from tests.framegen import texture

    good = [
        cv2.imencode(".jpg", np.clip(texture(120, 160, seed=k), 0, 255).astype(np.uint8))[
            1
        ].tobytes()
        for k in range(9)
    ]
    garbage = np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8).tobytes()
    server, port = _mjpeg_server([*good, garbage])
    try:
        camera = CvCamera(f"http://127.0.0.1:{port}/cam.mjpg", open_timeout_s=5.0)
        frames = [camera.read() for _ in range(30)]
        camera.close()
    finally:
        server.close()
    assert all(f is not None for f in frames)
    bad = [f for f in frames if f is not None and f.jpeg is not None and f.jpeg == garbage]
    assert len(bad) >= 2
