"""Colour-space conversions of the vision stack (thesis section 4.2), vectorised over arrays.

YUV -> RGB uses the thesis's formulas, which are BT.601 full range:

    R = Y + 1.403 (V - 128)
    G = Y - 0.344 (U - 128) - 0.714 (V - 128)
    B = Y + 1.773 (U - 128)

(The thesis prints the G row as ``- 0.344 (V - 128) - 0.714 (U - 127)``: the U and V factors
are swapped there, and 127 is a typo; with them as printed, grey would not map to grey. This
module uses the standard BT.601 coefficients, which the thesis's own reference gives.)

Against OpenCV: the YUV of a V4L2 YUYV frame is what OpenCV calls YCrCb, so the matching call is
``cv2.cvtColor(yuv[..., [0, 2, 1]], cv2.COLOR_YCrCb2RGB)`` (channels Y, Cr = V, Cb = U); it
agrees with ``yuv_to_rgb`` to one level. OpenCV's ``COLOR_YUV2RGB`` is analogue YUV, with other
coefficients (R = Y + 1.140 V ...), and differs by tens of levels on saturated colours. Its
packed ``COLOR_YUV2RGB_YUY2`` assumes video range (Y in 16..235: R = 1.164 (Y - 16) +
1.596 (V - 128) ...), where the NAO's frames and the thesis use full range: up to 14 levels apart.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def yuyv_to_yuv444(yuyv: np.ndarray) -> np.ndarray:
    """Unpack YUYV ``(H, 2W)`` into per-pixel YUV ``(H, W, 3)`` uint8, each chroma pair
    shared by the two pixels of its macropixel."""
    h, w2 = yuyv.shape
    out = np.empty((h, w2 // 2, 3), dtype=np.uint8)
    out[..., 0] = yuyv[:, 0::2]
    out[:, 0::2, 1] = out[:, 1::2, 1] = yuyv[:, 1::4]
    out[:, 0::2, 2] = out[:, 1::2, 2] = yuyv[:, 3::4]
    return out


def rgb_of_yuv(y: Any, u: Any, v: Any) -> tuple[Any, Any, Any]:
    """R, G, B of Y, U, V (numbers or arrays, U and V centred on 128), unclipped floats: the
    module's formulas, for means and single values as well as images."""
    u, v = u - 128.0, v - 128.0
    return y + 1.403 * v, y - 0.344 * u - 0.714 * v, y + 1.773 * u


def yuv_to_rgb(yuv: np.ndarray) -> np.ndarray:
    """YUV ``(..., 3)`` (any numeric dtype, 0..255) to RGB uint8 ``(..., 3)``, clipped."""
    yuv = np.asarray(yuv, dtype=np.float32)
    rgb = np.stack(rgb_of_yuv(yuv[..., 0], yuv[..., 1], yuv[..., 2]), axis=-1)
    return np.clip(rgb + 0.5, 0.0, 255.0).astype(np.uint8)


def rgb_to_yuyv(rgb: np.ndarray) -> np.ndarray:
    """RGB ``(H, W, 3)`` uint8 (``W`` even) to the YUYV ``(H, 2W)`` bytes a camera delivers: the
    inverse of ``yuv_to_rgb`` (Y from BT.601's weights, U and V from the same factors), each
    pixel pair's chroma averaged, rounded and clipped to bytes."""
    rgb = np.asarray(rgb, dtype=np.float32)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    y = 0.299 * r + 0.587 * g + 0.114 * b
    u = (b - y) / 1.773 + 128.0
    v = (r - y) / 1.403 + 128.0
    h, w = y.shape
    out = np.empty((h, 2 * w), dtype=np.uint8)
    out[:, 0::2] = np.clip(y + 0.5, 0.0, 255.0)
    out[:, 1::4] = np.clip(0.5 * (u[:, 0::2] + u[:, 1::2]) + 0.5, 0.0, 255.0)
    out[:, 3::4] = np.clip(0.5 * (v[:, 0::2] + v[:, 1::2]) + 0.5, 0.0, 255.0)
    return out


def yuyv_to_grey(yuyv: np.ndarray) -> np.ndarray:
    """The luma plane of a YUYV frame, ``(H, W)`` uint8 (a copy)."""
    return np.ascontiguousarray(yuyv[:, 0::2])


def yuyv_to_rgb(yuyv: np.ndarray) -> np.ndarray:
    """YUYV ``(H, 2W)`` to RGB ``(H, W, 3)`` uint8."""
    return yuv_to_rgb(yuyv_to_yuv444(yuyv))


def rgb_to_hsv(rgb: np.ndarray) -> np.ndarray:
    """RGB ``(..., 3)`` 0..255 to HSV ``(..., 3)`` int16: H in degrees 0..359, S and V 0..255.

    The thesis's formulas (section 4.2) with the hue differences divided by ``max - min``
    (the thesis's text divides by ``S``, a typo: the standard hexcone model, which its
    reference defines, divides by the chroma ``max - min``). Grey pixels get hue 0.

    OpenCV's ``COLOR_RGB2HSV`` on uint8 differs by convention: its hue is halved to fit a byte
    (0..179). Its ``COLOR_RGB2HSV_FULL`` scales hue to 0..255 instead.
    """
    rgb = np.asarray(rgb, dtype=np.float32)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    v = rgb.max(axis=-1)
    delta = v - rgb.min(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(v > 0, 255.0 * delta / v, 0.0)
        safe = np.where(delta > 0, delta, 1.0)
        h = np.where(
            v == r,
            60.0 * (g - b) / safe,
            np.where(v == g, 120.0 + 60.0 * (b - r) / safe, 240.0 + 60.0 * (r - g) / safe),
        )
    h = np.where(delta > 0, np.mod(h, 360.0), 0.0)
    out = np.stack([np.floor(h + 0.5) % 360, np.floor(s + 0.5), v], axis=-1)
    return out.astype(np.int16)


def yuv_to_hsv(yuv: np.ndarray) -> np.ndarray:
    """YUV ``(..., 3)`` to HSV, through the thesis's YUV->RGB (clipped to bytes) then
    ``rgb_to_hsv``: the same path the LUT is built on."""
    return rgb_to_hsv(yuv_to_rgb(yuv))
