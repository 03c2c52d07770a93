"""Each stream's payload, encoded in the frame server's pool (never on the vision thread).

Every function takes a snapshot, the message type, the JPEG quality (0 where it does not
apply) and the configuration (for the painted image's colours), so the server can cache and
share one encoding per frame and stream among all the clients that asked for it.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from vision.colorspace import yuyv_to_rgb
from vision.painting import paint_detections
from vision.serve.stream_protocol import MessageType, pack_index
from vision.serve.vision_loop import Snapshot


def png(rgb: np.ndarray) -> bytes:
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(rgb).save(out, "PNG", compress_level=1)
    return out.getvalue()


def encode_raw(snap: Snapshot, kind: MessageType, quality: int, config: Any) -> bytes:
    from PIL import Image

    rgb = yuyv_to_rgb(snap.frame.yuyv)
    if kind is MessageType.RAW_PNG:
        return png(rgb)
    out = io.BytesIO()
    Image.fromarray(rgb).save(out, "JPEG", quality=quality)
    return out.getvalue()


def encode_index(snap: Snapshot, kind: MessageType, quality: int, config: Any) -> bytes:
    return pack_index(snap.index)


def encode_painted(snap: Snapshot, kind: MessageType, quality: int, config: Any) -> bytes:
    return png(paint_detections(snap.index, snap.detections, config))


ENCODERS = {"raw": encode_raw, "index": encode_index, "painted": encode_painted}
