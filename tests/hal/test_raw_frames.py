"""Raw YUYV frame dumps (NBFRM, .yuv, .raw) read as frames and replayed through file://."""

from __future__ import annotations

import numpy as np
import pytest

import hal
from hal.errors import CameraUriError, FrameFileError
from hal.raw_frames import frame_files, parse_size, read_frame_file
from vision.cli import main as vision


def yuyv_frame(width: int, height: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (height, 2 * width), dtype=np.uint8)


def nbfrm_bytes(yuyv: np.ndarray) -> bytes:
    """As Northern Bites' tools wrote them: the image, then a version and 48 joint values."""
    trailer = "0 " + " ".join("0.000000" for _ in range(48))
    return yuyv.tobytes() + trailer.encode("ascii")


@pytest.fixture
def dumps(tmp_path):
    """Twelve NBFRM files whose numbers sort differently as text and as numbers."""
    folder = tmp_path / "field_a"
    folder.mkdir()
    frames = {}
    for n in (0, 4, 8, 12, 16, 100):
        frames[n] = yuyv_frame(320, 240, n)
        (folder / f"capture_{n}.NBFRM").write_bytes(nbfrm_bytes(frames[n]))
    return folder, frames


def test_an_nbfrm_file_is_its_image_and_its_trailer(dumps):
    folder, frames = dumps
    raw = read_frame_file(folder / "capture_12.NBFRM")
    assert (raw.width, raw.height) == (320, 240)
    assert np.array_equal(raw.yuyv, frames[12])
    assert raw.trailer[0] == 0 and len(raw.trailer) == 49


def test_a_640x480_nbfrm_is_told_by_its_trailer(tmp_path):
    big = yuyv_frame(640, 480, 1)
    (tmp_path / "big.nbfrm").write_bytes(nbfrm_bytes(big))
    raw = read_frame_file(tmp_path / "big.nbfrm")
    assert (raw.width, raw.height) == (640, 480) and np.array_equal(raw.yuyv, big)


def test_a_short_or_damaged_nbfrm_names_the_file(tmp_path):
    short = tmp_path / "short.NBFRM"
    short.write_bytes(yuyv_frame(320, 240, 2).tobytes()[:-100])
    with pytest.raises(FrameFileError, match=r"short\.NBFRM: not an NBFRM frame \(153,500 bytes"):
        read_frame_file(short)
    binary = tmp_path / "binary.NBFRM"
    binary.write_bytes(yuyv_frame(320, 240, 3).tobytes() + bytes([200, 1, 7]))
    with pytest.raises(FrameFileError, match=r"binary\.NBFRM"):
        read_frame_file(binary)


def test_a_plain_dump_takes_its_size_from_its_bytes_or_as_given(tmp_path):
    frame = yuyv_frame(320, 240, 4)
    (tmp_path / "a.yuv").write_bytes(frame.tobytes())
    assert np.array_equal(read_frame_file(tmp_path / "a.yuv").yuyv, frame)
    odd = yuyv_frame(200, 100, 5)
    (tmp_path / "odd.raw").write_bytes(odd.tobytes())
    with pytest.raises(FrameFileError, match="40,000 bytes is no YUYV frame of a known size"):
        read_frame_file(tmp_path / "odd.raw")
    assert np.array_equal(read_frame_file(tmp_path / "odd.raw", (200, 100)).yuyv, odd)
    with pytest.raises(FrameFileError, match="a 320x240 YUYV frame is 153,600"):
        read_frame_file(tmp_path / "odd.raw", (320, 240))


def test_sizes_are_checked():
    assert parse_size("320x240") == (320, 240)
    for bad in ("320", "321x240", "0x10", "axb", "320x240x2"):
        with pytest.raises(ValueError):
            parse_size(bad)


def test_folders_and_globs_list_frames_in_natural_order(dumps, tmp_path):
    folder, _ = dumps
    names = [p.name for p in frame_files(folder)]
    assert names == [f"capture_{n}.NBFRM" for n in (0, 4, 8, 12, 16, 100)]
    assert [p.name for p in frame_files(f"{folder}/capture_1*.NBFRM")] == [
        "capture_12.NBFRM",
        "capture_16.NBFRM",
        "capture_100.NBFRM",
    ]
    with pytest.raises(FrameFileError, match="the pattern matches no file"):
        frame_files(f"{folder}/*.yuv")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FrameFileError, match="a folder without frame dumps"):
        frame_files(empty)


def test_file_uri_replays_a_folder_of_dumps_and_loops(dumps):
    folder, frames = dumps
    with hal.open_camera(f"file://{folder}?rate=fast&loop=1") as camera:
        assert (camera.info.width, camera.info.height) == (320, 240)
        seen = [camera.capture() for _ in range(8)]
        with pytest.raises(hal.ControlError, match="cannot be re-exposed"):
            camera.apply({"gain": 3})
    order = (0, 4, 8, 12, 16, 100, 0, 4)
    assert all(np.array_equal(f.yuyv, frames[n]) for f, n in zip(seen, order, strict=True))
    assert [f.sequence for f in seen] == list(range(8))
    with hal.open_camera(f"file://{folder}/capture_1[26].NBFRM?rate=fast") as camera:
        camera.capture(), camera.capture()
        with pytest.raises(hal.EndOfRecording):
            camera.capture()


def test_file_uri_refuses_what_it_cannot_play(dumps, tmp_path):
    folder, _ = dumps
    with pytest.raises(CameraUriError, match="matches no file"):
        hal.open_camera(f"file://{folder}/*.yuv")
    with pytest.raises(CameraUriError, match="size="):
        hal.open_camera(f"file://{folder}?size=big")
    (folder / "capture_200.NBFRM").write_bytes(nbfrm_bytes(yuyv_frame(640, 480, 9)))
    with hal.open_camera(f"file://{folder}?rate=fast") as camera:
        for _ in range(6):
            camera.capture()
        with pytest.raises(FrameFileError, match=r"capture_200\.NBFRM: 640x480, but the first"):
            camera.capture()


def test_vision_run_reads_dumps(dumps, capsys):
    folder, _ = dumps
    assert vision(["run", "--camera", f"file://{folder}?rate=fast", "--frames", "3"]) == 0
    assert "3 frames from file://" in capsys.readouterr().out
