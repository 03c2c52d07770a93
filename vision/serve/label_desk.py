"""The frame server's labelling page (``/label``): its HTTP side.

The page steps through the served ``file://`` camera's frames (``vision.evaluation.labelling``),
shows each with its label, or else the detector's own proposal (the ball and the goal colours
the pipeline finds with the calibration in use, no tracking: the frames are labelled one by one),
and saves what the user accepts:

* ``GET /label/api/frames``: the frames (file, index, labelled or not), the goal colours, the
  labels file, or why there is nothing to label;
* ``GET /label/api/frame/{k}``: frame ``k``'s size, label and proposal, in frame pixels;
* ``GET /label/api/image/{k}``: frame ``k`` as PNG;
* ``POST /label/api/frame/{k}`` (JSON ``{"balls": [...], "goals": [...]}``): save its label.

A save must come from the server's own page (same origin, a JSON body: another site's form
cannot write the file), and every label is checked before anything is written.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Awaitable, Callable
from typing import Any

import numpy as np
from aiohttp import web

import hal
from vision.colorspace import yuyv_to_rgb
from vision.config import Config
from vision.errors import VisionError
from vision.evaluation.labelling import LabelSource, LabelStore, check_label
from vision.index_image import subsampling
from vision.pipeline import Pipeline
from vision.profile import Profile
from vision.serve.server_security import same_origin
from vision.serve.stream_encoding import png

#: Largest label body accepted, bytes (eight balls and every goal colour fit in a few hundred).
MAX_LABEL_BYTES = 4096


class LabelDesk:
    """The labelling page's routes for one served camera.

    Parameters
    ----------
    camera : hal.Camera
        The served camera, open (only its description is read here: the frames are read from
        its files).
    profile : Profile
        The detection profile (the goal colours, the index width).
    tables : callable
        ``() -> (config, lut, version)``: the calibration in use, for the proposals.
    run : callable
        Runs a blocking job off the event loop (``await run(job, *args)``).
    """

    def __init__(
        self,
        camera: hal.Camera,
        profile: Profile,
        tables: Callable[[], tuple[Config, np.ndarray, int]],
        run: Callable[..., Awaitable[Any]],
    ) -> None:
        self.profile = profile
        self._tables = tables
        self._run = run
        self._pipeline: tuple[int, Pipeline] | None = None
        self._pipeline_lock = threading.Lock()  # proposals run on a pool of worker threads
        self.problem: str | None = None
        self.source: LabelSource | None = None
        self.store: LabelStore | None = None
        try:
            self.source = LabelSource(camera)
            self.store = LabelStore(self.source.directory)
        except VisionError as exc:
            self.problem = str(exc)

    def add_routes(self, app: web.Application) -> None:
        app.router.add_get("/label/api/frames", self._frames)
        app.router.add_get("/label/api/frame/{k}", self._frame)
        app.router.add_post("/label/api/frame/{k}", self._save)
        app.router.add_get("/label/api/image/{k}", self._image)

    # --- handlers ---------------------------------------------------------------------------

    async def _frames(self, request: web.Request) -> web.Response:
        if self.source is None or self.store is None:
            return web.json_response({"frames": [], "problem": self.problem})
        store = self.store
        return web.json_response(
            {
                "frames": [
                    {"file": f.file, "index": f.index, "labelled": store.label(f) is not None}
                    for f in self.source.frames
                ],
                "goal_colours": list(self.profile.goal.colours),
                "labels_file": str(store.path),
                "problem": None,
            }
        )

    async def _frame(self, request: web.Request) -> web.Response:
        source, store, k = self._at(request)
        yuyv = await self._run(source.yuyv, k)
        frame = source.frames[k]
        return web.json_response(
            {
                "k": k,
                "file": frame.file,
                "index": frame.index,
                "width": yuyv.shape[1] // 2,
                "height": yuyv.shape[0],
                "label": _without_place(store.label(frame)),
                "proposal": await self._run(self._propose, yuyv),
            }
        )

    async def _image(self, request: web.Request) -> web.Response:
        source, _, k = self._at(request)
        yuyv = await self._run(source.yuyv, k)
        body = await self._run(lambda: png(yuyv_to_rgb(yuyv)))
        return web.Response(body=body, content_type="image/png")

    async def _save(self, request: web.Request) -> web.Response:
        if not same_origin(request) or request.content_type != "application/json":
            raise web.HTTPForbidden(text="labels are saved from the server's own page\n")
        source, store, k = self._at(request)
        body = await request.content.read(MAX_LABEL_BYTES + 1)
        if len(body) > MAX_LABEL_BYTES:
            raise web.HTTPRequestEntityTooLarge(MAX_LABEL_BYTES, len(body))
        try:
            label = check_label(json.loads(body), self.profile.goal.colours)
        except (ValueError, UnicodeDecodeError) as exc:
            raise web.HTTPBadRequest(text=f"label not saved: {exc}\n") from None
        try:
            await self._run(store.save, source.frames[k], label)
        except OSError as exc:
            raise web.HTTPInternalServerError(
                text=f"label not saved: {store.path}: {exc.strerror}\n"
            ) from None
        labelled = sum(store.label(f) is not None for f in source.frames)
        return web.json_response({"ok": True, "labelled": labelled, "file": str(store.path)})

    # --- helpers ----------------------------------------------------------------------------

    def _at(self, request: web.Request) -> tuple[LabelSource, LabelStore, int]:
        if self.source is None or self.store is None:
            raise web.HTTPConflict(text=f"{self.problem}\n")
        try:
            k = int(request.match_info["k"])
        except ValueError:
            raise web.HTTPNotFound() from None
        if not 0 <= k < len(self.source):
            raise web.HTTPNotFound(text=f"no frame {k}: there are {len(self.source)}\n")
        return self.source, self.store, k

    def _propose(self, yuyv: np.ndarray) -> dict[str, Any]:
        """What the pipeline finds in one frame, in frame pixels (on a worker thread)."""
        config, lut, version = self._tables()
        with self._pipeline_lock:
            if self._pipeline is None or self._pipeline[0] != version:
                self._pipeline = (version, Pipeline(config, self.profile, track=False, lut=lut))
            found = self._pipeline[1].process(yuyv)
        s = subsampling(yuyv.shape[1] // 2, self.profile.index_width)
        balls = []
        if found.ball is not None:
            x, y = found.ball.centre
            balls.append({"x": x * s, "y": y * s, "r": found.ball.radius * s, "full": True})
        return {"balls": balls, "goals": sorted({g.colour for g in found.goals})}


def _without_place(label: dict[str, Any] | None) -> dict[str, Any] | None:
    """A stored label as the page edits it: its balls and goals."""
    if label is None:
        return None
    return {k: v for k, v in label.items() if k in ("balls", "goals")}
