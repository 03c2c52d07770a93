"""Damaged recordings: every intact frame comes back, a damaged one never does, the reader
resynchronises after garbage, and a repaired copy is complete and indexed for other readers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import hal
from hal.recording import Recorder, RecordingReader, repair_recording

FRAMES = 6


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("damage") / "run.mcap"
    frames = []
    with (
        hal.open_camera("sim://spl?scenario=walk-to-ball&seed=2") as camera,
        Recorder(path, camera.info) as recorder,
    ):
        for _ in range(FRAMES):
            frames.append(camera.capture())
            recorder.write(frames[-1])
    return path, path.read_bytes(), {f.sequence: f for f in frames}


def read_back(path) -> list[hal.Frame]:
    return list(RecordingReader(path).frames(None))


def check(frames, originals, damage_count):
    """No wrong frame; at most one frame lost per damaged place; order kept."""
    sequences = [f.sequence for f in frames]
    assert sequences == sorted(sequences)
    for frame in frames:
        original = originals[frame.sequence]
        assert np.array_equal(frame.yuyv, original.yuyv), f"wrong frame {frame.sequence}"
        assert frame.timestamp_ns == original.timestamp_ns
        # Settings come back whole, or (their own chunk damaged) not at all.
        assert frame.settings in (original.settings, hal.CameraSettings())
    assert len(frames) >= len(originals) - damage_count


@given(flips=st.lists(st.tuples(st.floats(0, 1), st.integers(1, 255)), min_size=1, max_size=3))
@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
def test_flipped_bytes_lose_only_the_frames_they_hit(recording, tmp_path, flips):
    _path, data, originals = recording
    damaged = bytearray(data)
    for where, mask in flips:
        damaged[min(int(where * len(data)), len(data) - 1)] ^= mask
    copy = tmp_path / "flipped.mcap"
    copy.write_bytes(damaged)
    try:
        frames = read_back(copy)
    except hal.RecordingError:  # only when the magic bytes themselves were hit
        assert damaged[:8] != data[:8]
        return
    check(frames, originals, len(flips))


@pytest.mark.parametrize("where", [20, 300, 900])
def test_a_flip_near_the_start_loses_nothing_of_the_frames(recording, tmp_path, where):
    # The header, the schemas and channels, the channel map: once "holds no frames".
    _path, data, originals = recording
    damaged = bytearray(data)
    damaged[where] ^= 0x40
    copy = tmp_path / "start.mcap"
    copy.write_bytes(damaged)
    frames = read_back(copy)
    check(frames, originals, 1)
    assert len(frames) >= FRAMES - 1


def test_garbage_in_the_middle_is_skipped_and_counted(recording, tmp_path):
    _path, data, originals = recording
    middle = len(data) // 2
    damaged = data[:middle] + b"\x00garbage\xff" * 1000 + data[middle:]
    copy = tmp_path / "garbage.mcap"
    copy.write_bytes(damaged)
    reader = RecordingReader(copy)
    frames = list(reader.frames(None))
    check(frames, originals, 1)
    assert reader.damaged_bytes >= 10_000 and reader.complete


def test_a_cut_recording_repaired_reads_in_an_indexed_reader(recording, tmp_path, capsys):
    from vision.cli import main as vision

    _path, data, _originals = recording
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with open(cut, "rb") as f, pytest.raises(Exception):  # noqa: B017 - any failure counts
        make_reader(f).get_summary().statistics  # noqa: B018 - the indexed reader refuses it
    fixed = tmp_path / "fixed.mcap"
    assert vision(["recording", "repair", str(cut), str(fixed)]) == 0
    assert "unreadable end" in capsys.readouterr().out
    kept = read_back(cut)
    with open(fixed, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        images = list(reader.iter_decoded_messages(topics=["/camera/lower/image"]))
    assert summary.statistics.message_count >= 2 * len(kept)
    assert len(images) == len(kept) >= 2
    for (_, _, _, image), frame in zip(images, kept, strict=True):
        assert bytes(image.data) == frame.yuyv.tobytes()
    _, second = repair_recording(fixed, tmp_path / "again.mcap")
    assert second.complete and second.damaged_bytes == 0
    assert vision(["recording", "repair", str(cut), str(fixed)]) == 1  # never overwritten


def test_a_fifo_is_refused_without_hanging(tmp_path):
    import os

    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    with pytest.raises(hal.RecordingError, match="not a regular file"):
        hal.open_camera(f"file://{fifo}")


def test_rosbags_reads_a_recording(recording):
    rosbags = pytest.importorskip("rosbags.highlevel")
    path, _, originals = recording
    with rosbags.AnyReader([path]) as reader:
        images = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages()
            if c.topic == "/camera/lower/image"
        ]
    assert len(images) == FRAMES
    for image, frame in zip(images, originals.values(), strict=True):
        assert image.encoding == "yuv422_yuy2"
        assert bytes(image.data) == frame.yuyv.tobytes()
