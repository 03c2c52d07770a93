"""Recording to MCAP and replaying it: identical frames, cut-off files, standard readers."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import hal
from hal.errors import RecordingError
from hal.recording import Recorder, RecordingReader
from vision.cli import main as vision


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    """Eight frames with settings changing, and the recording of them."""
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    frames = []
    with (
        hal.open_camera("sim://spl?scenario=walk-to-ball&seed=4") as cam,
        Recorder(path, cam.info) as rec,
    ):
        cam.apply({"auto_exposure": False, "auto_gain": False})
        for i in range(8):
            cam.apply({"exposure": 80 + 10 * i})
            frames.append(cam.capture())
            rec.write(frames[-1])
    return path, frames


def replay_all(uri: str) -> list[hal.Frame]:
    out = []
    with hal.open_camera(uri) as camera:
        while True:
            try:
                out.append(camera.capture())
            except hal.EndOfRecording:
                return out


def test_replay_gives_back_the_same_frames_settings_and_times(original):
    path, frames = original
    replayed = replay_all(f"file://{path}?rate=fast")
    assert len(replayed) == len(frames)
    for a, b in zip(frames, replayed, strict=True):
        assert np.array_equal(a.yuyv, b.yuyv)
        assert (a.timestamp_ns, a.sequence, a.camera) == (b.timestamp_ns, b.sequence, b.camera)
        assert a.settings == b.settings


@pytest.mark.parametrize("fraction", [0.15, 0.5, 0.93])
def test_a_cut_off_recording_replays_every_complete_frame(original, tmp_path, fraction):
    path, frames = original
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    with hal.open_camera(f"file://{cut}?rate=fast") as camera:
        assert not camera.complete and camera.skipped_bytes > 0
        n = camera.frame_count
    replayed = replay_all(f"file://{cut}?rate=fast")
    assert len(replayed) == n >= int(len(frames) * fraction) - 1
    for a, b in zip(frames, replayed, strict=False):
        assert np.array_equal(a.yuyv, b.yuyv)
    with hal.open_camera(f"file://{cut}?rate=fast") as camera:
        for _ in range(n):
            camera.capture()
        with pytest.raises(hal.EndOfRecording, match=r"cut off: the last \d+ bytes"):
            camera.capture()


def test_looping_keeps_time_and_sequence_increasing(original):
    path, frames = original
    with hal.open_camera(f"file://{path}?rate=fast&loop=1") as camera:
        got = [camera.capture() for _ in range(2 * len(frames) + 1)]
    stamps = [f.timestamp_ns for f in got]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    assert [f.sequence for f in got] == list(range(len(got)))
    assert np.array_equal(got[len(frames)].yuyv, frames[0].yuyv)


def test_recorded_rate_is_kept(original):
    path, frames = original
    with hal.open_camera(f"file://{path}") as camera:
        camera.capture()
        # The next frame is a frame period (33 ms) later: a 1 ms timeout expires first, and the
        # frame is not lost.
        with pytest.raises(hal.CaptureTimeoutError, match="next recorded frame"):
            camera.capture(timeout=0.001)
        assert camera.capture().sequence == frames[1].sequence


def test_standard_mcap_readers_decode_the_recording(original):
    path, frames = original
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        images = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/camera/lower/image"])]
    # Every camera of the device gets its channels up front, whether it took frames or not.
    assert topics == {
        "/camera/description": "humanoid_vision/msg/CameraDescription",
        "/camera/lower/settings": "humanoid_vision/msg/CameraSettings",
        "/camera/lower/image": "sensor_msgs/msg/Image",
        "/camera/upper/settings": "humanoid_vision/msg/CameraSettings",
        "/camera/upper/image": "sensor_msgs/msg/Image",
    }
    assert images[0].encoding == "yuv422_yuy2" and images[0].step == 1280
    assert bytes(images[3].data) == frames[3].yuyv.tobytes()
    # What ros2 bag play needs: each channel's offered QoS.
    assert all(
        "reliability: 1" in c.metadata["offered_qos_profiles"] for c in summary.channels.values()
    )


def test_log_times_are_wall_clock_and_stamps_the_capture_clock(original):
    import time

    path, frames = original
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        logged = [
            (m.log_time, d.header)
            for _, _, m, d in reader.iter_decoded_messages(topics=["/camera/lower/image"])
        ]
    year_s = 365 * 24 * 3600
    for (log_time, header), frame in zip(logged, frames, strict=True):
        assert abs(log_time / 1e9 - time.time()) < year_s  # not 1970, as Foxglove showed
        assert header.stamp.sec * 1_000_000_000 + header.stamp.nanosec == frame.timestamp_ns
    gaps = np.diff([t for t, _ in logged])
    assert np.array_equal(gaps, np.diff([f.timestamp_ns for f in frames]))


def test_a_file_that_is_not_mcap_is_refused(tmp_path):
    bad = tmp_path / "notes.mcap"
    bad.write_text("hello")
    with pytest.raises(hal.RecordingError, match="not an MCAP recording"):
        hal.open_camera(f"file://{bad}")
    with pytest.raises(hal.CameraUriError, match="no such recording"):
        hal.open_camera(f"file://{tmp_path}/missing.mcap")


def test_a_recording_is_never_overwritten(original, capsys):
    path, _ = original
    before = path.read_bytes()
    assert vision(["record", "--out", str(path), "--frames", "2"]) == 1
    assert "never overwritten" in capsys.readouterr().err
    assert path.read_bytes() == before


def test_vision_record_writes_what_vision_run_replays(tmp_path, capsys):
    out = tmp_path / "nao.mcap"
    uri = "nao:///dev/video0?emulate=1&scenario=static-ball&seed=1"
    assert vision(["record", "--camera", uri, "--out", str(out), "--frames", "5"]) == 0
    assert "wrote 5 frames" in capsys.readouterr().out
    reader = RecordingReader(out).scan()
    assert reader.complete and reader.frame_counts == {"lower": 5}
    assert reader.description["driver"] == "nao"
    assert vision(["run", "--camera", f"file://{out}?rate=fast", "--frames", "10"]) == 0
    assert "5 frames from file://" in capsys.readouterr().out


def test_each_camera_of_a_recording_replays_its_own_frames(tmp_path):
    path = tmp_path / "both.mcap"
    with (
        hal.open_camera("sim://spl?scenario=static-ball&seed=2") as cam,
        Recorder(path, cam.info) as rec,
    ):
        for name in ("lower", "upper", "lower"):
            cam.select(name)
            for _ in range(2):
                rec.write(cam.capture())
    with hal.open_camera(f"file://{path}?rate=fast") as replay:
        assert replay.info.cameras == ("lower", "upper")
        assert [replay.capture().camera for _ in range(4)] == ["lower"] * 4
        with pytest.raises(hal.EndOfRecording):
            replay.capture()
        replay.select("upper")
        assert replay.frame_count == 2
        assert [f.camera for f in (replay.capture(), replay.capture())] == ["upper", "upper"]


NOTE_SCHEMA = ("test_msgs/msg/Note", "uint32 step\nstring text")


def test_messages_beside_the_frames_replay_untouched_and_a_ros2_reader_decodes_them(tmp_path):
    path = tmp_path / "notes.mcap"
    with (
        hal.open_camera("sim://spl?scenario=static-ball&seed=2") as cam,
        Recorder(path, cam.info, topics={"/robot/note": NOTE_SCHEMA}) as rec,
    ):
        for step in range(3):
            frame = cam.capture()
            rec.write(frame)
            rec.write_message("/robot/note", {"step": step, "text": f"n{step}"}, frame.timestamp_ns)
        with pytest.raises(RecordingError, match="no topic /robot/other"):
            rec.write_message("/robot/other", {}, 0)
    with hal.open_camera(f"file://{path}?rate=fast") as replay:
        assert [replay.capture().sequence for _ in range(3)] == [0, 1, 2]
    with open(path, "rb") as file:
        reader = make_reader(file, decoder_factories=[DecoderFactory()])
        notes = [(m.step, m.text) for *_, m in reader.iter_decoded_messages(topics=["/robot/note"])]
    assert notes == [(0, "n0"), (1, "n1"), (2, "n2")]


def test_a_topic_of_the_cameras_own_is_refused_and_no_file_is_left(tmp_path):
    path = tmp_path / "clash.mcap"
    with hal.open_camera("sim://spl?scenario=static-ball&seed=2") as cam:
        with pytest.raises(RecordingError, match="the camera's own"):
            Recorder(path, cam.info, topics={"/camera/lower/image": NOTE_SCHEMA})
    assert not path.exists()
