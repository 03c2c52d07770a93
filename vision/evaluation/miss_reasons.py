"""Why a labelled frame was scored as it was (``vision eval --frames DIR --why``).

For each fully visible labelled ball the detector missed and each false ball, the candidate
that decided it and what the rules measured on it; the same for each labelled goal colour not
reported and each false goal. Everything is in index-image pixels, as the detectors see it.

* **missed ball** (in a frame where no fully visible ball was found: the pipeline reports
  one): the candidate whose centre lies nearest the labelled one (within three
  radii), the rule that rejected it (``vision.ball.RULES``) or ``not_nearest`` when it passed
  every rule but another ball was reported, and its measures. With no candidate near, the
  rule is ``no_candidate`` and the measure the share of the labelled disc in the ball's
  colour: the colour class does not hold the ball.
* **false ball**: the reported candidate (rule ``accepted``) and its measures.
* **missed goal**: of that colour's post candidates, the one that got furthest through the
  rules (``vision.goals.POST_RULES``), or ``no_pair`` when posts were found but no goal made
  of them (no pair fits, and no post alone both stands apart from its colour, its
  ``surround`` at most the profile's ``max_lone_surround``, and, its top and foot in view, is
  as tall and thin as a post, ``lone_min_elongation``), or ``no_candidate`` when no column of
  the colour was long enough.
* **false goal**: its posts' candidates (rule ``accepted``) and their measures.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from vision.ball import RULES as BALL_RULES
from vision.goals import POST_RULES, PostCandidate
from vision.pipeline import Detections

#: A candidate further than this many labelled radii from a missed ball is not its.
NEAR_RADII = 3.0


def _ball_measures(c: Any) -> dict[str, Any]:
    return {
        "centre": [round(c.centre[0], 1), round(c.centre[1], 1)],
        "radius": round(c.radius, 2),
        "area": c.area,
        "visible": c.visible,
        "overhang": c.overhang,
        "fill": c.fill,
        "roundness": c.roundness,
        "background": c.background,
        "reject": c.reject,
        "own_colour": c.own_colour,
        "below_edge": c.below_edge,
        "core": c.core,
    }


def _post_measures(c: PostCandidate) -> dict[str, Any]:
    return {
        "columns": [c.x0, c.x1],
        "top": c.top,
        "base": c.base,
        "rise": c.rise,
        "sink": c.sink,
        "cut_by_top": c.cut_by_top,
        "foot_below": c.foot_below,
        "faded": c.faded,
        "pieces": c.pieces,
        "elongation": c.elongation,
        "carpet": c.carpet,
        "colour_fill": c.colour_fill,
        "side_colour": c.side_colour,
        "foot": c.foot,
        "surround": c.surround,
        "expected_width": c.expected_width,
    }


def _progress(c: PostCandidate) -> int:
    """How far a candidate got through the post rules (one past the last rule: all)."""
    return len(POST_RULES) if c.accepted or c.paired_only else POST_RULES.index(c.rejected_by)


def explain_frame(
    detections: Detections,
    index: np.ndarray,
    balls: Sequence[tuple[float, float, float, bool]],
    goals: Sequence[str] | None,
    ball_mask: int,
) -> list[dict[str, Any]]:
    """The reasons for one frame's misses and false detections.

    Parameters
    ----------
    detections : Detections
        The pipeline's result on the frame.
    index : numpy.ndarray
        Its index image.
    balls : sequence
        The labelled balls ``(x, y, r, full)`` in index-image pixels.
    goals : sequence of str, optional
        The goal colours labelled in view (None: not labelled for goals).
    ball_mask : int
        The ball colour's index-image bit.
    """
    out: list[dict[str, Any]] = []
    reported = detections.ball
    right = [b for b in balls if reported is not None and math.dist(reported.centre, b[:2]) <= b[2]]
    candidates = list(detections.ball_candidates)
    found_one = any(b[3] for b in right)  # the frame's ball was found (one is reported)
    for x, y, r, full in balls:
        if not full or found_one:
            continue
        near = [c for c in candidates if math.dist(c.centre, (x, y)) <= NEAR_RADII * max(r, 1.0)]
        item: dict[str, Any] = {"kind": "missed_ball", "label": [round(x, 1), round(y, 1), r]}
        if near:
            c = min(near, key=lambda c: math.dist(c.centre, (x, y)))
            item["rule"] = c.rejected_by or "not_nearest"
            item["measures"] = _ball_measures(c)
        else:
            rows, cols = np.ogrid[: index.shape[0], : index.shape[1]]
            disc = (cols - x) ** 2 + (rows - y) ** 2 <= r * r
            share = float(((index[disc] & ball_mask) != 0).mean()) if disc.any() else 0.0
            item["rule"] = "no_candidate"
            item["measures"] = {"ball_colour_in_disc": round(share, 3)}
        out.append(item)
    if reported is not None and not right:
        chosen = [c for c in candidates if c.accepted and c.centre == reported.centre]
        item = {"kind": "false_ball", "rule": "accepted"}
        if chosen:
            item["measures"] = _ball_measures(chosen[0])
        out.append(item)
    if goals is None:
        return out
    found = {g.colour for g in detections.goals}
    posts = list(detections.post_candidates)
    for colour in goals:
        if colour in found:
            continue
        mine = [c for c in posts if c.colour == colour]
        item = {"kind": "missed_goal", "colour": colour}
        if not mine:
            item["rule"] = "no_candidate"
        else:
            best = max(mine, key=lambda c: (_progress(c), c.height))
            item["rule"] = "no_pair" if _progress(best) == len(POST_RULES) else best.rejected_by
            item["measures"] = _post_measures(best)
        out.append(item)
    for goal in detections.goals:
        if goal.colour in goals:
            continue
        bases = {p.base for p in goal.posts}
        chosen = [c for c in posts if c.colour == goal.colour and c.base_point in bases]
        out.append(
            {
                "kind": "false_goal",
                "colour": goal.colour,
                "rule": "accepted",
                "measures": [_post_measures(c) for c in chosen],
            }
        )
    return out


def rule_counts(reasons: Iterable[dict[str, Any]]) -> dict[str, dict[str, int]]:
    """Per kind (``missed_ball``, ``false_ball``, ``missed_goal``, ``false_goal``), how many
    reasons name each rule."""
    counts: dict[str, Counter[str]] = {}
    for item in reasons:
        counts.setdefault(item["kind"], Counter())[item["rule"]] += 1
    return {kind: dict(c.most_common()) for kind, c in sorted(counts.items())}


#: Every rule a reason may name, for the docs and the tests.
ALL_RULES = (*BALL_RULES, *POST_RULES, "not_nearest", "no_candidate", "no_pair", "accepted")
