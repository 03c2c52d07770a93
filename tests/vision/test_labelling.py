"""The labelling page's server side: which frames it steps through, what it proposes, and how
``labels.json`` is written (atomically, the previous file kept, other files' labels left as
they were), refused from other sites and for bad labels."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import pytest

import hal
from tests.hal.test_raw_frames import nbfrm_bytes
from tests.vision.serving import background_server
from vision.errors import VisionError
from vision.evaluation.labelled import load_labels
from vision.evaluation.labelling import LabelSource, LabelStore, check_label


def _json(url: str, body: dict | None = None, headers: dict | None = None):
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(url, data=data, headers=headers or {})
    with urllib.request.urlopen(request, timeout=30) as answer:
        return json.load(answer)


@pytest.fixture
def dumps(tmp_path):
    """Three NBFRM frames of the simulated field with a ball, and a label of another file."""
    folder = tmp_path / "field"
    folder.mkdir()
    with hal.open_camera("sim://spl?scenario=static-ball&seed=2") as camera:
        for n in (1, 2, 10):
            # 320x240, as the NAO V3 logs are: every other row and macropixel
            yuyv = camera.capture().yuyv.reshape(480, 320, 4)[::2, ::2].reshape(240, 640)
            (folder / f"capture_{n}.NBFRM").write_bytes(nbfrm_bytes(yuyv))
    (folder / "old.png").write_bytes(b"")  # labelled before, by hand: its label must stay
    (folder / "labels.json").write_text(
        json.dumps(
            {
                "format": "humanoid-vision-labels",
                "version": 1,
                "frames": [{"file": "old.png", "balls": [], "goals": ["sky_blue"]}],
            }
        )
    )
    return folder


def test_a_folder_of_dumps_is_labelled_file_by_file(dumps):
    with hal.open_camera(f"file://{dumps}") as camera:
        source = LabelSource(camera)
    assert [f.file for f in source.frames] == [
        "capture_1.NBFRM",
        "capture_2.NBFRM",
        "capture_10.NBFRM",
    ]
    assert source.yuyv(2).shape == (240, 640)
    store = LabelStore(source.directory)
    store.save(source.frames[1], check_label({"balls": [{"x": 10, "y": 20, "r": 3}]}, ["yellow"]))
    labels = {f.file: f for f in load_labels(dumps)}  # the reader vision eval uses
    assert labels["capture_2.NBFRM"].balls[0].r == 3 and labels["capture_2.NBFRM"].goals is None
    assert labels["old.png"].goals == ("sky_blue",)
    backup = json.loads((dumps / "labels.json.bak").read_text())
    assert [f["file"] for f in backup["frames"]] == ["old.png"]


def test_a_recording_is_labelled_by_frame_number_in_either_direction(tmp_path):
    from tests.vision.serving import record_frames

    kept = record_frames(tmp_path / "run.mcap", 5)
    with hal.open_camera(f"file://{tmp_path / 'run.mcap'}") as camera:
        source = LabelSource(camera)
    assert [(f.file, f.index) for f in source.frames] == [("run.mcap", k) for k in range(5)]
    for k in (3, 1, 4, 0):  # back and forth, as the page's keys go
        assert (source.yuyv(k) == kept[k].yuyv).all()
    with pytest.raises(IndexError):
        source.yuyv(5)


def test_a_live_camera_and_a_damaged_labels_file_are_refused_with_what_to_do(tmp_path):
    with hal.open_camera("sim://spl") as camera, pytest.raises(VisionError, match="file://"):
        LabelSource(camera)
    (tmp_path / "labels.json").write_text("{not json")
    with pytest.raises(VisionError, match="move it away"):
        LabelStore(tmp_path)
    assert (tmp_path / "labels.json").read_text() == "{not json"  # never overwritten


@pytest.mark.parametrize(
    "label, why",
    [
        ({"balls": [{"x": 1, "y": 2}]}, "numbers x, y and r"),
        ({"balls": [{"x": 1, "y": 2, "r": -1}]}, "radius > 0"),
        ({"balls": [{"x": "nan", "y": 2, "r": 1}]}, "finite"),
        ({"balls": [], "goals": ["red"]}, "goals"),
        ({"balls": [{"x": 1, "y": 2, "r": 1, "full": "yes"}]}, "true or false"),
        ([], "an object"),
    ],
)
def test_bad_labels_are_refused(label, why):
    with pytest.raises(ValueError, match=why):
        check_label(label, ["yellow", "sky_blue"])


def test_the_page_api_proposes_saves_and_refuses_other_sites(dumps):
    with background_server(f"file://{dumps}?rate=fast&loop=1") as server:
        base = server.url
        listed = _json(f"{base}/label/api/frames")
        assert [f["labelled"] for f in listed["frames"]] == [False, False, False]
        assert listed["goal_colours"] == ["yellow", "sky_blue"]
        frame = _json(f"{base}/label/api/frame/0")
        assert (frame["width"], frame["height"], frame["label"]) == (320, 240, None)
        assert set(frame["proposal"]) == {"balls", "goals"}
        headers = {"Content-Type": "application/json", "Origin": base}
        saved = _json(f"{base}/label/api/frame/0", {"balls": [], "goals": []}, headers)
        assert saved["labelled"] == 1
        assert _json(f"{base}/label/api/frame/0")["label"] == {"balls": [], "goals": []}
        refused = [
            ({"Content-Type": "application/json", "Origin": "http://evil.example"}, 403),
            ({"Content-Type": "text/plain", "Origin": base}, 403),  # a form's body
            (headers, 400),  # with a bad label below
        ]
        for sent, status in refused:
            body = {"balls": [{"x": 1}]} if status == 400 else {"balls": []}
            with pytest.raises(urllib.error.HTTPError) as caught:
                _json(f"{base}/label/api/frame/1", body, sent)
            assert caught.value.code == status
        with pytest.raises(urllib.error.HTTPError) as caught:
            _json(f"{base}/label/api/frame/3")
        assert caught.value.code == 404
    assert [f.file for f in load_labels(dumps)] == ["capture_1.NBFRM", "old.png"]
