"""Camera geometry (hal.geometry): the one-pixel ray-plane point against the vectorised
intersections it stands in for where a detector places one thing a frame."""

from __future__ import annotations

import numpy as np
import pytest

from hal.geometry import (
    CameraPose,
    Intrinsics,
    ground_intersections,
    plane_intersections,
    plane_point,
)


def test_one_pixels_plane_point_is_the_vectorised_intersections_for_that_pixel():
    # Any pose (the camera above, at or below the plane; looking down, level or up; rolled),
    # any pixel (on the image or beyond it, above the horizon or below), any plane height:
    # the same place, and no place exactly where the arrays say there is none.
    rng = np.random.default_rng(7)
    nao = Intrinsics.nao()
    seen = {"ground": 0, "up": 0, "none": 0}
    for _ in range(400):
        position = (
            float(rng.uniform(-3, 3)),
            float(rng.uniform(-2, 2)),
            float(rng.uniform(-0.3, 1.0)),
        )
        angles = rng.uniform([-np.pi, -1.2, -0.4], [np.pi, 1.2, 0.4])
        pose = CameraPose.from_angles(position, *map(float, angles))
        pixels = rng.uniform([-100, -100], [740, 580], size=(6, 2))
        height = float(rng.choice([0.0, 0.0325, 0.8]))
        for upward, vectorised in ((False, ground_intersections), (True, plane_intersections)):
            points, hit = vectorised(pose, pixels, nao, height)
            for (u, v), point, ok in zip(pixels.tolist(), points, hit, strict=True):
                one = plane_point(pose, u, v, nao, height, upward=upward)
                if not ok:
                    assert one is None
                    seen["none"] += 1
                    continue
                assert one == pytest.approx(tuple(point), abs=1e-9)
                seen["up" if upward else "ground"] += 1
    assert min(seen.values()) > 100  # each case was met many times


def test_a_binned_camera_sees_each_point_at_its_blocks_place():
    # pixel (u, v) of a 2x2-binned image is the block around (2u + 0.5, 2v + 0.5)
    full = Intrinsics.nao()
    half = full.binned(2)
    assert (half.width, half.height) == (320, 240)
    pose = CameraPose.from_angles((0.0, 0.0, 0.5), 0.0, 0.3)
    for point in ((2.0, 0.4, 0.0), (1.0, -0.3, 0.2)):
        (u, v), _ = pose.project(np.array(point), full)
        (u2, v2), _ = pose.project(np.array(point), half)
        assert (u2, v2) == pytest.approx(((u - 0.5) / 2, (v - 0.5) / 2))
    assert full.binned(1) == full
