"""*auto: all*: every class a field needs, proposed from one frozen frame, without a click.

The frame must show the field, a line, the ball and a goal post. The field and the lines are
proposed as the page's own buttons do (``propose_field``, ``propose_white``). The ball and the
posts, which a user otherwise clicks or drags a rectangle over, are found by the detectors
themselves: the frame is classified once with the field and the lines just proposed and with
wide classes for the ball and each goal colour (``WIDE``: hue windows that hold those objects
on a well balanced camera and through a teal cast alike, minus every colour of the field and
the lines), and the pipeline's ball and goal rules pick from what those classes hold the round
thing on the carpet and the tall thin ones that stand on it. The ball found becomes the click
of *auto: ball* (``propose_from_click``); the tallest post of a goal found, for each colour,
sets that colour from the pixels of its inner part the wide class held (what a rectangle
dragged inside it gives, without what lies behind its edges). Such a class is kept only where,
classified with it, the frame shows a goal of that colour again (``_goal_share``). Where the
wide class finds no such post (on real frames of RoboCup 2009 a wall or the stands seen
through a teal cast fill the wide sky-blue window, and a post in front of them is part of one
patch), windows of its hue range ``NARROW_SPANS`` wide are searched in turn, and of those
whose post's class passes, the class whose pixels lie in the frame's posts the most is kept. A
class whose object was not found is set to hold nothing (``_empty``), and the reply says so: the
user clicks or drags that one. Kept as it was, a class made for another camera may hold some of
this one's carpet, which then gives way to it: posts everywhere.

Requires
    the configuration being calibrated (its other classes: the red the ball rules reject),
    the detection profile (which classes are the field, the lines, the ball and the goals),
    one frame's YUYV bytes.
Provides
    the proposed classes, and for each class the profile names what was found for it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from vision.config import ColourClass, Config, in_hue_window
from vision.goals import PostCandidate
from vision.lut import build_lut
from vision.pipeline import Detections, Pipeline
from vision.profile import Profile
from vision.serve.class_ranges import (
    CHROMATIC_MIN_S,
    CHROMATIC_MIN_V,
    class_from_pixels,
    frame_yuv_hsv,
    propose_field,
    propose_from_click,
    propose_white,
)

#: The hue windows (degrees, the first may exceed the second: it wraps through 0) the wide
#: classes search, by the role of the class. They hold the object on a camera of sound white
#: balance (the packaged classes: orange 13-33, yellow 39-62, sky-blue 192-222) and through
#: the teal cast of the NAO V3 frames of RoboCup 2009 (the clicked calibrations of three
#: fields: the ball 305-21, yellow posts 58-136, sky-blue 216-247); what the field and the
#: lines hold is taken out of them, so they may cross the carpet's hue.
WIDE = {"ball": (300, 45), "yellow": (35, 140), "sky_blue": (185, 255)}
#: Share of a post's width, and of its height, left out on each side of the rectangle taken
#: inside it: its edges blend into what is behind it.
POST_INSET = 0.25
#: Least height over width, in view, of a post a class is set from (a whole post: about 8).
MIN_ELONGATION = 4.0
#: Fewest of a post's pixels a class is set from.
MIN_POST_PIXELS = 20
#: Widths (degrees) of the hue windows searched, NARROW_STEP apart, inside a goal colour's
#: wide window where the wide class found no post it could keep: on field C of RoboCup 2009
#: the wide sky-blue held the hall behind the post too; 215-235 held the post alone.
NARROW_SPANS = (20, 30, 40)
NARROW_STEP = 10


@dataclass
class AutoProposal:
    """What *auto: all* proposed: the classes it set, and for each class the profile names
    what it found (a note a user reads)."""

    classes: list[ColourClass] = field(default_factory=list)
    found: dict[str, str] = field(default_factory=dict)


def _empty(colour: ColourClass) -> ColourClass:
    """``colour`` holding nothing a camera shows: black at full saturation, which no pixel is."""
    return replace(colour, hue=(0, 0), saturation=(255, 255), value=(0, 0))


def _wide(colour: ColourClass, hue: tuple[int, int]) -> ColourClass:
    return replace(colour, hue=hue, saturation=(CHROMATIC_MIN_S, 255), value=(CHROMATIC_MIN_V, 255))


def _search_pipeline(config: Config, profile: Profile, wide: dict[str, ColourClass]) -> Pipeline:
    """A pipeline whose table holds ``config``'s field and lines and the ``wide`` classes,
    each of those only where neither the field nor the lines hold the colour."""
    search = replace(
        config,
        colours=tuple(wide.get(c.name, c) for c in config.colours),
    )
    lut = build_lut(search)  # once: not kept in the disk cache, which is for configs in use
    taken = search.colour(profile.field_colour).mask | search.colour(profile.lines.colour).mask
    wide_bits = 0
    for name in wide:
        wide_bits |= search.colour(name).mask
    lut[(lut & taken) != 0] &= np.uint8(~wide_bits & 0xFF)
    # A wide class's upper hue bound is not where the ball's own hue lies: no min_core here.
    profile = replace(profile, ball=replace(profile.ball, core_hue_span=0.0))
    return Pipeline(search, profile, lut=lut, track=False)


def _best_post(found: Detections, colour: str) -> PostCandidate | None:
    """The tallest accepted post of ``colour`` that belongs to a goal found and is tall and
    thin in view (``MIN_ELONGATION``, even where the image's top edge cuts it): a post alone,
    or a wide thing the top edge cuts (a leg, a wall's edge through the wide class), is not
    trusted to set a class. A goal's post whose colour is patchy groups into several posts
    side by side, which belong to it too; one whose lower part faded (``PostCandidate.faded``:
    before the boards its colour blends into theirs) is taken only where no other is. On field
    B of RoboCup 2009 such a post's class saw 11.5 % of the field's goals, the other half of
    that post beside it 40.4 %."""
    posts = [
        p
        for p in found.post_candidates
        if p.colour == colour and p.accepted and p.elongation >= MIN_ELONGATION
    ]
    bases = [post.base[0] for goal in found.goals if goal.colour == colour for post in goal.posts]
    in_goal = [p for p in posts if any(p.x0 - 1 <= x <= p.x1 + 1 for x in bases)]
    beside = [p for p in posts if any(p.x1 >= q.x0 - 1 and p.x0 <= q.x1 + 1 for q in in_goal)]
    return max(beside, key=lambda p: (p.faded == 0, p.pieces == 1, p.base - p.top), default=None)


def _at_index(hsv: np.ndarray, rows: np.ndarray, cols: np.ndarray, scale: float) -> np.ndarray:
    """The frame's ``hsv`` at the index image's ``rows`` and ``cols`` (``scale`` frame pixels
    per index pixel): ``(len(rows), len(cols), 3)``."""
    frame_rows = np.minimum((rows * scale).astype(int), hsv.shape[0] - 1)
    frame_cols = np.minimum((cols * scale).astype(int), hsv.shape[1] - 1)
    picked: np.ndarray = hsv[np.ix_(frame_rows, frame_cols)]
    return picked


def _post_class(
    colour: ColourClass,
    hsv: np.ndarray,
    index: np.ndarray,
    bit: int,
    post: PostCandidate,
    scale: float,
) -> ColourClass | None:
    """``colour`` from the pixels of the post's inner part (``POST_INSET`` of its width and
    height off each side) that the wide class held: what made it a post, not what is behind
    its edges, nor its faded lower part (``PostCandidate.faded``). None when too few are left
    to set a class from."""
    end = post.base - post.faded  # where its colour ends
    dx = int((post.x1 - post.x0 + 1) * POST_INSET)
    dy = int((end - post.top + 1) * POST_INSET / 2)
    rows = np.arange(post.top + dy, end - dy + 1)
    cols = np.arange(post.x0 + dx, post.x1 - dx + 1)
    held = (index[np.ix_(rows, cols)] & bit) != 0
    if held.sum() < MIN_POST_PIXELS:
        return None
    pixels = _at_index(hsv, rows, cols, scale)[held]
    return class_from_pixels(colour, pixels)


def _narrow_windows(hue: tuple[int, int]) -> list[tuple[int, int]]:
    """The hue windows (degrees) ``NARROW_SPANS`` wide, ``NARROW_STEP`` apart, inside the
    window ``hue`` (which may wrap through 0)."""
    lo, hi = hue
    arc = (hi - lo) % 360
    return [
        (((lo + start) % 360), ((lo + start + span) % 360))
        for span in NARROW_SPANS
        for start in range(0, arc - span + 1, NARROW_STEP)
    ]


def _goal_share(config: Config, profile: Profile, yuyv: np.ndarray, colour: str) -> float | None:
    """Classified with ``config``, the share of ``colour``'s pixels in the frame that lie in
    its accepted posts, or None where the frame then shows no goal of that colour: a class set
    from a post must find that post's goal again (one set from a leg in jeans or a patch of the
    stands, shaped like a post in a wide class, finds none)."""
    lut = build_lut(config)  # (not the disk cache's: a trial, not a config in use)
    pipeline = Pipeline(config, profile, lut=lut, track=False)
    pipeline.lut = pipeline.prepare_lut(lut)
    found = pipeline.process(yuyv, keep_index=True)
    assert found.index is not None
    if not any(goal.colour == colour for goal in found.goals):
        return None
    held = (found.index & config.colour(colour).mask) != 0
    in_posts = 0
    for post in found.post_candidates:
        if post.colour == colour and post.accepted:
            in_posts += int(held[post.top : post.base + 1, post.x0 : post.x1 + 1].sum())
    return in_posts / max(int(held.sum()), 1)


#: A post's class tried (``_search_post``): its share in posts, the class, the post.
_Trial = tuple[float, ColourClass, PostCandidate]


def _search_post(
    proposed: Config,
    decided: Config,
    profile: Profile,
    yuyv: np.ndarray,
    hsv: np.ndarray,
    search: Pipeline,
    found: Detections,
    colour: str,
) -> tuple[ColourClass, PostCandidate] | None:
    """``colour``'s class from the best post the wide class found, kept where, with it among the
    classes ``decided`` so far, it finds that post's goal again (``_goal_share``); else the same
    in each narrower window of the wide one's hue (``_narrow_windows``: the wide class's pixels
    outside it left out of the index image, the goal stage run again on it), keeping the class
    whose pixels lie in posts the most. None where no window gives one."""
    assert found.index is not None and found.boundary is not None
    bit = proposed.colour(colour).mask
    scale = (yuyv.shape[1] // 2) / found.index.shape[1]
    h, w = found.index.shape
    hue = _at_index(hsv, np.arange(h), np.arange(w), scale)[..., 0]

    def tried(index: np.ndarray, seen: Detections) -> _Trial | None:
        post = _best_post(seen, colour)
        if post is None:
            return None
        proposal = _post_class(proposed.colour(colour), hsv, index, bit, post, scale)
        if proposal is None:
            return None
        trial = replace(
            decided,
            colours=tuple(proposal if c.name == colour else c for c in decided.colours),
        )
        share = _goal_share(trial, profile, yuyv, colour)
        return None if share is None else (share, proposal, post)

    kept = tried(found.index, found)
    if kept is None:
        trials = []
        for window in _narrow_windows(WIDE[colour]):
            index = found.index.copy()
            index[~in_hue_window(hue, window)] &= np.uint8(~bit & 0xFF)
            goals, candidates = search.find_goals(index, found.boundary)
            seen = replace(found, goals=tuple(goals), post_candidates=candidates)
            trial = tried(index, seen)
            if trial is not None:
                trials.append(trial)
        kept = max(trials, key=lambda t: t[0], default=None)
    return None if kept is None else (kept[1], kept[2])


def propose_all(config: Config, profile: Profile, yuyv: np.ndarray) -> AutoProposal:
    """The field, the lines, the ball and each goal colour proposed from one frame (see the
    module docstring); ``ValueError`` when the frame shows no field or no line."""
    roles = {"field": profile.field_colour, "white": profile.lines.colour}
    _, hsv = frame_yuv_hsv(yuyv)
    out = AutoProposal()
    field_class = propose_field(config.colour(roles["field"]), hsv)
    white = propose_white(config.colour(roles["white"]), hsv, field_class)
    out.classes += [field_class, white]
    out.found[field_class.name] = "the frame's carpet"
    out.found[white.name] = "what is brighter and greyer than the carpet, on it"
    proposed = replace(
        config,
        colours=tuple(
            {field_class.name: field_class, white.name: white}.get(c.name, c)
            for c in config.colours
        ),
    )
    goal_colours = [c for c in profile.goal.colours if c in proposed.names and c in WIDE]
    wide = {profile.ball.colour: _wide(proposed.colour(profile.ball.colour), WIDE["ball"])}
    wide |= {c: _wide(proposed.colour(c), WIDE[c]) for c in goal_colours}
    search = _search_pipeline(proposed, profile, wide)
    found = search.process(yuyv, keep_index=True)
    assert found.index is not None
    scale = (yuyv.shape[1] // 2) / found.index.shape[1]
    ball = found.ball
    name = profile.ball.colour
    if ball is None:
        out.classes.append(_empty(proposed.colour(name)))  # as a post's, below
        out.found[name] = "no ball found: press auto: ball and click it"
    else:
        x, y = (
            min(int(v * scale), n - 1) for v, n in zip(ball.centre, hsv.shape[1::-1], strict=True)
        )
        out.classes.append(propose_from_click(proposed.colour(name), hsv, x, y))
        out.found[name] = f"the ball at ({x}, {y})"
    # What the posts' classes are tried among: the field, the lines and the ball as proposed,
    # the goal colours not yet set holding nothing (a class made for another camera may hold
    # this one's carpet, which then gives way to it).
    decided = replace(
        proposed,
        colours=tuple(
            out.classes[-1] if c.name == name else _empty(c) if c.name in goal_colours else c
            for c in proposed.colours
        ),
    )
    for colour in goal_colours:
        result = _search_post(proposed, decided, profile, yuyv, hsv, search, found, colour)
        if result is None:
            # Kept as it was, a class made for another camera holds some of this one's carpet
            # or walls (through a teal cast the packaged sky-blue is the carpet's far edge),
            # and the carpet gives way to it: posts everywhere. Until a rectangle sets it, it
            # holds nothing.
            out.classes.append(_empty(proposed.colour(colour)))
            out.found[colour] = f"no {colour} post found: drag a rectangle inside one"
            continue
        proposal, post = result
        out.classes.append(proposal)
        x0, x1 = round(post.x0 * scale), round(post.x1 * scale + scale - 1)
        out.found[colour] = f"the post in columns {x0}-{x1}"
    return out
