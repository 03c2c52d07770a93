from __future__ import annotations

import pytest

import hal


@pytest.mark.parametrize("uri", ["", "sim", "/dev/video0", "sim:spl"])
def test_malformed_uri_shows_the_expected_form(uri):
    with pytest.raises(
        hal.CameraUriError, match=r"malformed: expected SCHEME://.*known schemes: .*sim://"
    ):
        hal.open_camera(uri)


def test_unknown_scheme_lists_the_known_ones():
    with pytest.raises(
        hal.CameraUriError, match=r"unknown scheme 'rtsp'; known schemes: .*nao://.*sim://.*uvc://"
    ):
        hal.open_camera("rtsp://robot/stream")


def test_unknown_parameter_lists_the_accepted_ones_with_their_meaning():
    with pytest.raises(hal.CameraUriError) as err:
        hal.open_camera("sim://spl?scenery=static-ball")
    assert "'scenery'" in str(err.value)
    assert "scenario (one of static-ball" in str(err.value)


def test_repeated_parameter_is_refused():
    with pytest.raises(hal.CameraUriError, match="'seed' is given twice"):
        hal.open_camera("sim://spl?seed=1&seed=2")


def test_query_that_is_not_key_value_pairs_is_refused():
    with pytest.raises(hal.CameraUriError, match="key=value"):
        hal.open_camera("sim://spl?static-ball")


@pytest.mark.parametrize(
    ("query", "expected"),
    [
        ("scenario=penalty", "one of static-ball"),
        ("seed=one", "a whole number >= 0"),
        ("light=-1", "dim, normal, bright or a positive number"),
        ("temperature=900", "1500..15000"),
        ("flicker=2", "0..1"),
        ("mains=55", "50 or 60"),
        ("delay=0", "frames >= 1"),
        ("camera=middle", "lower or upper"),
    ],
)
def test_bad_parameter_value_says_what_is_expected(query, expected):
    with pytest.raises(hal.CameraUriError, match=expected):
        hal.open_camera(f"sim://spl?{query}")


def test_unknown_world_is_refused():
    with pytest.raises(
        hal.CameraUriError, match="unknown simulated world 'moon'; known: spl, maze"
    ):
        hal.open_camera("sim://moon")


def test_parse_uri_splits_parts():
    uri = hal.parse_uri("nao:///dev/video0?i2c=/dev/i2c-0&camera=lower")
    assert (uri.scheme, uri.host, uri.path) == ("nao", "", "/dev/video0")
    assert dict(uri.params) == {"i2c": "/dev/i2c-0", "camera": "lower"}
