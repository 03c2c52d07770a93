"""The calibration page's requests: read a frame's pixels, change a colour class, propose one,
save the config; and the colour table that follows every change.

Requires
    the config being edited (``LiveCalibration``), the detection profile (which classes are
    the field, the lines and the ball), and for each request the frame it works on (the
    client's frozen one or the newest: the server's choice, not this module's).
Provides
    each request's reply, and each new colour table to ``on_table`` once it is ready: the
    table is rebuilt off the event loop's thread, and a table older than one already handed on
    is dropped.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from vision.config import ColourClass
from vision.profile import Profile
from vision.serve import class_ranges
from vision.serve.auto_calibration import propose_all
from vision.serve.live_calibration import LiveCalibration, class_json

#: Runs a job on the server's worker threads and awaits its result.
Run = Callable[..., Awaitable[Any]]


def roles(profile: Profile) -> dict[str, str]:
    """The classes the profile uses for the field, the lines and the ball."""
    return {
        "field": profile.field_colour,
        "white": profile.lines.colour,
        "ball": profile.ball.colour,
    }


class CalibrationEdits:
    """The calibration requests of ``vision serve``, one method each.

    Parameters
    ----------
    calibration : LiveCalibration
        The configuration the page edits and saves.
    profile : Profile
        The detection profile (its roles: ``roles``).
    lut, prepare_lut : numpy.ndarray, callable
        The colour table in use, and how the pipeline turns a new raw table into one.
    run : callable
        ``await run(job, *args)`` runs ``job`` off the event loop's thread.
    on_table : callable
        ``await on_table(lut, version)``: a new table is in force (the server hands it to the
        vision loop and wakes its clients).
    """

    def __init__(
        self,
        calibration: LiveCalibration,
        profile: Profile,
        lut: np.ndarray,
        prepare_lut: Callable[[np.ndarray], np.ndarray],
        run: Run,
        on_table: Callable[[np.ndarray, int], Awaitable[None]],
    ) -> None:
        self.calibration = calibration
        self.profile = profile
        self.lut, self.version = lut, 0
        self._prepare_lut = prepare_lut
        self._run = run
        self._on_table = on_table
        # One thread: the config's edits and saves happen in the order they were asked.
        self._edits = ThreadPoolExecutor(max_workers=1, thread_name_prefix="lut")
        self._background: set[asyncio.Future[Any]] = set()

    def close(self) -> None:
        self._edits.shutdown(wait=False, cancel_futures=True)

    async def pixel(self, yuyv: np.ndarray, x: int, y: int) -> dict[str, Any]:
        yuv, hsv = await self._run(class_ranges.pixel_values, yuyv, x, y)
        config = self.calibration.config
        return {
            "x": x,
            "y": y,
            "yuv": yuv,
            "hsv": hsv,
            "classes": class_ranges.classes_holding(config, np.array(hsv)),
        }

    async def histograms(self, yuyv: np.ndarray) -> dict[str, Any]:
        _, hsv = await self._run(class_ranges.frame_yuv_hsv, yuyv)
        return {"histograms": class_ranges.histograms(hsv)}

    async def set_class(self, name: str, ranges: dict[str, Any]) -> dict[str, Any]:
        return await self._change(self.calibration.with_ranges(name, ranges))

    async def widen(self, yuyv: np.ndarray, x: int, y: int, name: str) -> dict[str, Any]:
        _, hsv = await self._run(class_ranges.pixel_values, yuyv, x, y)
        return await self._change(class_ranges.widen(self.calibration.colour(name), np.array(hsv)))

    async def region(self, yuyv: np.ndarray, name: str, rect: Any) -> dict[str, Any]:
        colour = self.calibration.colour(name)
        return await self._change(
            await self._run(class_ranges.class_from_region, yuyv, colour, rect)
        )

    def auto_class(self, what: str, name: str | None) -> ColourClass:
        """The class an automatic proposal for ``what`` (field, white, ball) changes."""
        return self.calibration.colour(name or roles(self.profile)[what])

    async def auto(
        self, yuyv: np.ndarray, what: str, colour: ColourClass, at: tuple[int, int] | None = None
    ) -> dict[str, Any]:
        """Propose ``colour``'s ranges from the frame: the field's, the lines' (inside the
        field), or the ball's from the clicked pixel ``at``."""
        _, hsv = await self._run(class_ranges.frame_yuv_hsv, yuyv)
        if what == "field":
            found = await self._run(class_ranges.propose_field, colour, hsv)
        elif what == "white":
            field = self.calibration.colour(roles(self.profile)["field"])
            found = await self._run(class_ranges.propose_white, colour, hsv, field)
        else:
            assert at is not None, "a ball is proposed from a clicked pixel"
            found = await self._run(class_ranges.propose_from_click, colour, hsv, *at)
        return await self._change(found)

    async def auto_all(self, yuyv: np.ndarray) -> dict[str, Any]:
        """*auto: all* (``vision.serve.auto_calibration``): every class the profile names,
        from this frame; the reply lists the classes changed and what was found for each."""
        proposal = await self._run(propose_all, self.calibration.config, self.profile, yuyv)
        changed = [await self._change(colour) for colour in proposal.classes]
        return {
            "classes": [c["class"] for c in changed],
            "found": proposal.found,
            "lut_version": changed[-1]["lut_version"],
        }

    async def save(self) -> dict[str, Any]:
        result: dict[str, Any] = await asyncio.get_running_loop().run_in_executor(
            self._edits, self.calibration.save
        )
        return result

    async def _change(self, colour: ColourClass) -> dict[str, Any]:
        """Take a class's new ranges and bring the table up to date off this thread; the
        reply carries the version whose frames show it."""
        version = self.calibration.change(colour)
        task = asyncio.ensure_future(self._apply_tables())
        self._background.add(task)  # held until done: the loop keeps only weak references
        task.add_done_callback(self._background.discard)
        return {"class": class_json(self.calibration.colour(colour.name)), "lut_version": version}

    async def _apply_tables(self) -> None:
        result = await asyncio.get_running_loop().run_in_executor(
            self._edits, self.calibration.apply
        )
        if result is None or result[1] < self.version:
            return  # another update got there first
        raw, version = result
        lut = await self._run(self._prepare_lut, raw)
        if version < self.version:
            return  # a newer table was prepared meanwhile
        self.lut, self.version = lut, version
        await self._on_table(lut, version)
