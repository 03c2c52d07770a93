"""Ray-cast renderer of the simulated hall: what each pixel sees, before the sensor.

A render gives, per pixel, the light reaching the sensor relative to the illuminance
(reflectance times shading; lamps emit), the material seen, and the distance along the ray.
The static part of the scene is rendered once per camera pose and cached, so a camera that
does not move only re-renders the ball's neighbourhood each frame; objects are intersected
only over their image-space bounding boxes.

Shading is Lambertian under an overhead light plus an ambient term, which is how a sports hall
lit from the ceiling looks: horizontal surfaces bright, vertical ones at about half, the ball
bright on top and dark below, with a soft contact shadow on the carpet.

On the floor the two terms have the colours of the scene's ``Lighting``: where a body hides
the lamps overhead, the warmer light bounced from the hall is left. Objects cast hard shadows
on the floor (their bounding boxes swept along the light; an upright cylinder as the square of
its area), and so does the robot carrying the camera; the ball's contact shadow, which also
falls on its tee, takes the lamps' light first. Objects themselves are lit by lamps on every
side of a real hall and keep the illuminant's colour. Line paint mirrors the hall's sheen the
more the flatter it is seen, after Schlick's approximation of the Fresnel term.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hal.geometry import CameraPose, Intrinsics
from hal.sim.raycast import intersect_sphere
from hal.sim.scene import ALBEDO, GROUND_MATERIALS, Cylinder, Material, Scene, SceneObject

#: Direction toward the hall's lights (mostly overhead).
LIGHT_DIRECTION = np.array([0.25, 0.15, 1.0]) / np.linalg.norm([0.25, 0.15, 1.0])
AMBIENT = 0.45
DIFFUSE = 0.55
#: Brightness of the ceiling (lit only by light bounced from the floor).
CEILING_SHADING = 0.35
#: Darkening at the centre of the ball's contact shadow, and its width in ball radii.
SHADOW_DEPTH = 0.6
SHADOW_WIDTH = 1.1
#: Objects lower than this (m) cast no shadow worth drawing (a hoop's 3 cm tube, a mat).
MIN_CASTER_HEIGHT = 0.035
#: The robot carrying the camera, as a shadow caster: half its body's width (m) and how far
#: below the camera its body ends (the head).
OWN_BODY_HALF_WIDTH = 0.09
OWN_BODY_BELOW_CAMERA = 0.08


@dataclass(frozen=True, slots=True)
class RenderResult:
    """One render: ``radiance`` is channel-planar ``(3, H, W)``, the other arrays ``(H, W)``;
    treat them as read-only.

    Attributes
    ----------
    radiance : numpy.ndarray
        float32 linear RGB relative to the illuminance (multiply by the illuminant's colour),
        channel-planar ``(3, H, W)``: the sensor model works per channel, and contiguous
        planes make its arithmetic several times faster than interleaved pixels.
    material : numpy.ndarray
        uint8 ``Material`` per pixel.
    depth : numpy.ndarray
        float32 distance along each pixel's ray to what it sees, metres.
    """

    radiance: np.ndarray
    material: np.ndarray
    depth: np.ndarray


def _ground_footprint(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse extent (1/m) along world x and y of each pixel's footprint on the ground,
    from the change of the ground point between neighbouring pixels."""
    fx = np.abs(np.diff(x, axis=1, append=x[:, -1:])) + np.abs(np.diff(x, axis=0, append=x[-1:]))
    fy = np.abs(np.diff(y, axis=1, append=y[:, -1:])) + np.abs(np.diff(y, axis=0, append=y[-1:]))
    # Next to the horizon a neighbour may lie on a wall: bound the footprint there.
    return 1.0 / np.clip(fx, 1e-4, 0.5), 1.0 / np.clip(fy, 1e-4, 0.5)


def _box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The eight corners ``(8, 3)`` of the axis-aligned box from ``lo`` to ``hi``."""
    return np.array(
        [[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])]
    )


def _shade(normal: np.ndarray) -> np.ndarray:
    lambert = normal @ LIGHT_DIRECTION.astype(np.float32)
    return AMBIENT + DIFFUSE * np.maximum(lambert, 0.0)


def _casters(objects: list[SceneObject]) -> np.ndarray:
    """Shadow-casting boxes ``(n, 6)``: lo xyz, hi xyz of each object tall enough to cast one;
    an upright cylinder becomes the square of its cross-section's area."""
    boxes = []
    for obj in objects:
        lo, hi = obj.bounds()
        if hi[2] < MIN_CASTER_HEIGHT:
            continue
        if isinstance(obj, Cylinder) and obj.axis == 2:
            half = obj.radius * np.sqrt(np.pi) / 2.0
            lo = np.array([obj.centre[0] - half, obj.centre[1] - half, lo[2]])
            hi = np.array([obj.centre[0] + half, obj.centre[1] + half, hi[2]])
        boxes.append(np.concatenate([lo, hi]))
    return np.array(boxes, dtype=np.float64).reshape(-1, 6)


def shadowed(x: np.ndarray, y: np.ndarray, box: np.ndarray, drift: np.ndarray) -> np.ndarray:
    """Which floor points ``(x, y)`` the box ``(lo xyz, hi xyz)`` hides from a lamp.

    A point is in shadow when the ray from it toward the lamp passes through the box: when
    some height ``z`` within the box's has ``(x, y) + z * drift`` inside its footprint,
    ``drift`` being the ray's horizontal run per metre of height.
    """
    z_lo = np.full(x.shape, box[2])
    z_hi = np.full(x.shape, box[5])
    for p, k in ((x, 0), (y, 1)):
        if abs(drift[k]) > 1e-9:
            a, b = (box[k] - p) / drift[k], (box[k + 3] - p) / drift[k]
            np.maximum(z_lo, np.minimum(a, b), out=z_lo)
            np.minimum(z_hi, np.maximum(a, b), out=z_hi)
        else:
            outside = (p < box[k]) | (p > box[k + 3])
            z_hi[outside] = -np.inf
    return z_lo <= z_hi


class Renderer:
    """Renders a ``Scene`` through a pinhole camera.

    Parameters
    ----------
    scene : Scene
        The static world.
    intrinsics : Intrinsics
        The camera's pinhole model.
    albedo : numpy.ndarray, optional
        Reflectance per material, ``(len(Material), 3)`` (default: ``hal.sim.scene.ALBEDO``;
        ``hal.sim.scene.hall_albedo`` gives another hall).
    """

    def __init__(
        self, scene: Scene, intrinsics: Intrinsics, albedo: np.ndarray | None = None
    ) -> None:
        self.scene = scene
        self.intrinsics = intrinsics
        self.albedo = ALBEDO if albedo is None else albedo
        self._directions = intrinsics.pixel_directions()
        self._objects: list[SceneObject] = scene.objects()
        # Their boxes' corners, projected together each frame: a frame sees a few of the
        # hundred-odd (one at a time, culling them took a tenth of a frame's render).
        self._object_corners = np.array([_box_corners(*obj.bounds()) for obj in self._objects])
        self._nets = scene.nets()
        self._net_corners = np.array([_box_corners(*net.bounds()) for net in self._nets])
        self._segments = scene.spl.line_segments() if scene.spl_markings else np.empty((0, 4))
        lighting = scene.lighting
        tint = np.asarray(lighting.ambient_tint, dtype=np.float64)
        # On the floor: the bounced light and the lamps' (the complement of its tint, so that
        # lit floor sees the illuminant itself: white balance is set on the lit carpet).
        level = AMBIENT + DIFFUSE * LIGHT_DIRECTION[2]
        self._floor_ambient = (AMBIENT * tint).astype(np.float32)
        self._floor_direct = (level - AMBIENT * tint).astype(np.float32)
        # Looked up per pixel (np.take: a tenth of np.where's or arithmetic's time on a band of
        # the frame): the floor's albedo off and on the carpet, its shading in and out of a
        # shadow.
        self._ground_albedo = np.ascontiguousarray(self.albedo[[Material.FLOOR, Material.CARPET]])
        self._floor_shading = np.array(
            [self._floor_ambient, self._floor_ambient + self._floor_direct], dtype=np.float32
        )
        self._casters = _casters(self._objects) if lighting.shadows else np.empty((0, 6))
        # The ball's contact shadow darkens each channel by its share of the lamps' light.
        weight = self._floor_direct / (self._floor_direct + self._floor_ambient)
        self._contact_weight = weight / weight.mean()
        self._cache_key: tuple | None = None
        self._cache: RenderResult | None = None

    # --- public ---------------------------------------------------------------------------

    def render(self, pose: CameraPose, ball: tuple[float, float] | None) -> RenderResult:
        """Render the scene from ``pose`` with the ball at ground position ``ball`` (or none)."""
        static = self.render_static(pose)
        if ball is None:
            return static
        return self._composite_ball(pose, static, ball)

    def render_static(self, pose: CameraPose) -> RenderResult:
        """Everything but the ball; cached while the pose stays the same."""
        key = pose.key()
        if key != self._cache_key:
            self._cache = self._render_static(pose)
            self._cache_key = key
        assert self._cache is not None
        return self._cache

    def world_directions(self, pose: CameraPose) -> np.ndarray:
        """Unit ray direction of every pixel in the world frame, ``(H, W, 3)`` float32."""
        return self._directions @ pose.rotation.T.astype(np.float32)

    # --- static layer ---------------------------------------------------------------------

    def _render_static(self, pose: CameraPose) -> RenderResult:
        o = np.asarray(pose.position, dtype=np.float32)
        d = self.world_directions(pose)
        h, w = d.shape[:2]
        hall = self.scene.hall

        # Every ray leaves the hall through exactly one face: the nearest plane ahead of it.
        with np.errstate(divide="ignore", invalid="ignore"):
            t_x = (np.copysign(hall.half_x, d[..., 0]) - o[0]) / d[..., 0]
            t_y = (np.copysign(hall.half_y, d[..., 1]) - o[1]) / d[..., 1]
            t_z = np.where(d[..., 2] > 0, hall.height - o[2], -o[2]) / d[..., 2]
        for t in (t_x, t_y, t_z):
            t[~(t > 0)] = np.inf  # behind the camera, or parallel to the plane
        depth = np.minimum(np.minimum(t_x, t_y), t_z)
        horizontal = t_z <= depth  # floor or ceiling
        face = np.where(horizontal, 2, np.where(t_x <= t_y, 0, 1))
        p = o + depth[..., None] * d

        # Zero-filled: floor pixels are overwritten by _shade_floor after the shared pass.
        material = np.zeros((h, w), dtype=np.uint8)
        shading = np.zeros((h, w), dtype=np.float32)
        radiance = np.empty((h, w, 3), dtype=np.float32)

        floor = horizontal & (d[..., 2] < 0)
        ceiling = horizontal & ~floor
        walls = ~horizontal

        self._shade_walls(p, face, walls, material, shading)
        self._shade_ceiling(p, ceiling, material, shading)
        np.multiply(np.take(self.albedo, material, axis=0), shading[..., None], out=radiance)
        lamp = material == Material.LAMP
        radiance[lamp] = self.albedo[Material.LAMP]
        self._shade_floor(pose, p, d, floor, material, radiance)

        windows = self._windows(pose, self._object_corners)
        for obj, window in zip(self._objects, windows, strict=True):
            if window is not None:
                self._draw_object(obj, window, o, d, depth, material, radiance)
        planar = np.ascontiguousarray(radiance.transpose(2, 0, 1))
        for net, window in zip(self._nets, self._windows(pose, self._net_corners), strict=True):
            if window is not None:
                self._draw_net(
                    net,
                    o,
                    d[window],
                    depth[window],
                    material[window],
                    planar[(slice(None), *window)],
                )
        return RenderResult(planar, material, depth)

    def _draw_net(self, net, o, d, depth, material, planes, only=None) -> None:
        """Blend ``net`` over the pixels of a window (``d``, ``depth``, ``material`` and planar
        ``planes`` are views of it; ``only``: a mask of the pixels to touch) where it lies in
        front of what they show; a pixel mostly string shows the net's material."""
        t, alpha = net.cover(o, d, self.intrinsics.focal_px)
        front = (t < depth) & (alpha > 0.0)
        if only is not None:
            front &= only
        if not front.any():
            return
        a = alpha[front]
        # Strings face every way: shade them as a surface lit from above at 45 degrees.
        lit = self.albedo[net.material][:, None] * np.float32(AMBIENT + 0.5 * DIFFUSE)
        planes[:, front] = planes[:, front] * (1.0 - a) + lit * a
        material[front] = np.where(a >= 0.5, net.material, material[front])

    def _shade_floor(self, pose, p, d, floor, material, radiance) -> None:
        # The floor fills a band of rows below the horizon: work on whole rows there with
        # plain array arithmetic (cheaper than gathering masked pixels), then keep floor pixels.
        rows = np.flatnonzero(floor.any(axis=1))
        if rows.size == 0:
            return
        band = slice(rows[0], rows[-1] + 1)
        cx, cy = self.scene.carpet_half_extent
        x, y = p[band, :, 0], p[band, :, 1]
        on_carpet = (np.abs(x) <= cx) & (np.abs(y) <= cy)
        if self.scene.spl_markings:
            coverage = self._line_coverage(x, y, *_ground_footprint(x, y))
        else:
            coverage = np.zeros(x.shape, np.float32)
        coverage[~on_carpet] = 0.0
        carpet = self.albedo[Material.CARPET]
        albedo = np.take(self._ground_albedo, on_carpet.view(np.uint8), axis=0)
        albedo += coverage[..., None] * (self.albedo[Material.LINE] - carpet)
        lit = self._floor_light(pose, band, x, y)
        shading = np.take(self._floor_shading, lit.view(np.uint8), axis=0)
        ground = albedo * shading
        lighting = self.scene.lighting
        if lighting.line_gloss > 0.0:
            # After Schlick's Fresnel term: the paint mirrors more of the hall the flatter it is
            # seen, and (a rough sheen, not a mirror) nothing seen from above.
            paint = coverage > 0.0  # a few percent of the floor's pixels
            cos = np.clip(-d[band, :, 2][paint], 0.0, 1.0)
            fresnel = (1.0 - cos) ** lighting.sheen_exponent
            share = (lighting.line_gloss * fresnel * coverage[paint])[:, None]
            line_lit = self.albedo[Material.LINE] * shading[paint]
            ground[paint] += share * (np.asarray(lighting.sheen, np.float32) - line_lit)
        mat = np.where(on_carpet, Material.CARPET, Material.FLOOR).astype(np.uint8)
        mat[coverage >= 0.5] = Material.LINE
        keep = floor[band]
        np.copyto(radiance[band], ground, where=keep[..., None])
        np.copyto(material[band], mat, where=keep)

    def _floor_light(
        self, pose: CameraPose, band: slice, x: np.ndarray, y: np.ndarray
    ) -> np.ndarray:
        """Whether the lamps' light reaches each floor point ``(x, y)`` of the image rows
        ``band`` (False in a shadow).

        Each body is shadowed from the ceiling lamp nearest above it: a hall has lamps on
        every side, so whichever way the robot faces, one may lie behind it and throw its
        shadow ahead, where its camera looks. Each shadow is worked out only over the pixels
        its ground rectangle covers.
        """
        lit = np.ones(x.shape, bool)
        if not self.scene.lighting.shadows:
            return lit
        cx, cy, cz = pose.position
        half = OWN_BODY_HALF_WIDTH
        body = np.array(
            [cx - half, cy - half, 0.0, cx + half, cy + half, cz - OWN_BODY_BELOW_CAMERA]
        )
        hall = self.scene.hall
        for box in (*self._casters, body):
            centre = 0.5 * (box[:2] + box[3:5])
            lamp = np.round(centre / hall.lamp_spacing) * hall.lamp_spacing
            drift = (lamp - centre) / hall.height
            # The ground rectangle that can lie in this box's shadow, and its pixels.
            reach = np.outer([box[2], box[5]], drift)
            lo = box[:2] - reach.max(axis=0)
            hi = box[3:5] - reach.min(axis=0)
            window = self._window(pose, np.array([*lo, 0.0]), np.array([*hi, 0.0]))
            if window is None:
                continue
            rows = slice(
                max(window[0].start, band.start) - band.start,
                max(min(window[0].stop, band.stop) - band.start, 0),
            )
            if rows.start >= rows.stop:
                continue
            wx, wy = x[rows, window[1]], y[rows, window[1]]
            near = (wx >= lo[0]) & (wx <= hi[0]) & (wy >= lo[1]) & (wy <= hi[1])
            if not near.any():
                continue
            patch = lit[rows, window[1]]
            patch[near] &= ~shadowed(wx[near], wy[near], box, drift)
        return lit

    def _line_coverage(
        self, x: np.ndarray, y: np.ndarray, inv_fx: np.ndarray, inv_fy: np.ndarray
    ) -> np.ndarray:
        """Fraction of each pixel's ground footprint covered by white line paint.

        Signed distances to the lines are measured in pixels (world distance over the pixel's
        footprint along that axis), so a line seen edge-on far away, narrower than a pixel,
        fades to a thin grey-green stroke instead of breaking into aliased dashes.
        """
        spl = self.scene.spl
        half_w = spl.line_width / 2.0
        r = np.hypot(x, y)
        radial = np.maximum(r, 1e-3) / (np.abs(x) / inv_fx + np.abs(y) / inv_fy + 1e-6)
        dist = (np.abs(r - spl.centre_circle_radius) - half_w) * radial
        for x0, y0, x1, y1 in self._segments:
            mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            hx, hy = 0.5 * (x1 - x0) + half_w, 0.5 * (y1 - y0) + half_w
            seg = np.maximum((np.abs(x - mx) - hx) * inv_fx, (np.abs(y - my) - hy) * inv_fy)
            np.minimum(dist, seg, out=dist)
        return np.clip(0.5 - dist, 0.0, 1.0)

    def _shade_walls(self, p, face, walls, material, shading) -> None:
        hall = self.scene.hall
        x, y, z = p[..., 0][walls], p[..., 1][walls], p[..., 2][walls]
        f = face[walls]
        # Which wall: 0 +x, 1 -x, 2 +y, 3 -y; "along" runs along the wall.
        index = np.where(f == 0, np.where(x > 0, 0, 1), np.where(y > 0, 2, 3))
        along = np.where(f == 0, y, x)
        mat = np.full(x.shape, Material.WALL, dtype=np.uint8)
        for poster in hall.posters:
            inside = (index == poster.wall) & (along >= poster.along[0])
            inside &= (along <= poster.along[1]) & (z >= poster.height[0])
            inside &= z <= poster.height[1]
            mat[inside] = poster.material
        material[walls] = mat
        normals = np.zeros((x.size, 3), dtype=np.float32)
        normals[np.arange(x.size), np.where(f == 0, 0, 1)] = np.where(
            (index == 0) | (index == 2), -1.0, 1.0
        )
        shading[walls] = _shade(normals)

    def _shade_ceiling(self, p, ceiling, material, shading) -> None:
        hall = self.scene.hall
        x, y = p[..., 0][ceiling], p[..., 1][ceiling]
        s = hall.lamp_spacing
        lamp = (np.abs((x + s / 2) % s - s / 2) < hall.lamp_size / 2) & (
            np.abs((y + s / 2) % s - s / 2) < hall.lamp_size / 2
        )
        material[ceiling] = np.where(lamp, Material.LAMP, Material.CEILING)
        shading[ceiling] = CEILING_SHADING

    # --- objects --------------------------------------------------------------------------

    def _window(self, pose: CameraPose, lo: np.ndarray, hi: np.ndarray):
        """Pixel rectangle ``(slice_v, slice_u)`` covering a world box, or None if unseen."""
        return self._windows(pose, _box_corners(lo, hi)[None])[0]

    def _windows(self, pose: CameraPose, corners: np.ndarray) -> list:
        """``_window`` of each box of ``corners`` ``(n, 8, 3)``, projected in one go."""
        if len(corners) == 0:
            return []
        pixels, depth = pose.project(corners, self.intrinsics)
        h, w = self.intrinsics.height, self.intrinsics.width
        unseen = (depth <= 0.0).all(axis=1)
        # A box straddling the camera plane has no tight bound (its corners project anywhere).
        straddles = (depth <= 0.01).any(axis=1)
        pixels = np.where(straddles[:, None, None], 0.0, pixels)
        u0, v0 = (np.floor(pixels.min(axis=1)).astype(int) - 1).T
        u1, v1 = (np.ceil(pixels.max(axis=1)).astype(int) + 2).T
        u0, v0 = np.maximum(u0, 0).tolist(), np.maximum(v0, 0).tolist()
        u1, v1 = np.minimum(u1, w).tolist(), np.minimum(v1, h).tolist()
        windows: list = []
        for i in range(len(corners)):
            if unseen[i]:
                windows.append(None)
            elif straddles[i]:
                windows.append((slice(0, h), slice(0, w)))
            elif u0[i] >= u1[i] or v0[i] >= v1[i]:
                windows.append(None)
            else:
                windows.append((slice(v0[i], v1[i]), slice(u0[i], u1[i])))
        return windows

    def _draw_object(self, obj, window, o, d, depth, material, radiance) -> None:
        dw = d[window]
        t, normal = obj.intersect(o, dw)
        closer = t < depth[window]
        if not closer.any():
            return
        points = o + t[closer][:, None] * dw[closer]
        mat = obj.material_at(points)
        depth[window][closer] = t[closer]
        material[window][closer] = mat
        radiance[window][closer] = self.albedo[mat] * _shade(normal[closer])[:, None]

    def _composite_ball(
        self, pose: CameraPose, static: RenderResult, ball: tuple[float, float]
    ) -> RenderResult:
        radius = self.scene.spl.ball_radius
        centre = np.array([ball[0], ball[1], radius])
        # The shadow falls below the ball, offset away from the light.
        shadow_xy = centre[:2] - LIGHT_DIRECTION[:2] / LIGHT_DIRECTION[2] * radius
        reach = 3.0 * radius
        lo = np.minimum(centre - radius, [*(shadow_xy - reach), 0.0])
        hi = np.maximum(centre + radius, [*(shadow_xy + reach), 0.0])
        window = self._window(pose, lo, hi)
        if window is None:
            return static
        radiance = static.radiance.copy()
        material = static.material.copy()
        depth = static.depth.copy()
        o = np.asarray(pose.position, dtype=np.float32)
        dw = self._directions[window] @ pose.rotation.T.astype(np.float32)
        # Contact shadow on the ground materials.
        mat_w = material[window]
        ground = np.isin(mat_w, GROUND_MATERIALS)
        planes = radiance[(slice(None), *window)]  # (3, h, w) view of the window
        if ground.any():
            hit = o + depth[window][ground][:, None] * dw[ground]
            r2 = ((hit[:, 0] - shadow_xy[0]) ** 2 + (hit[:, 1] - shadow_xy[1]) ** 2) / (
                SHADOW_WIDTH * radius
            ) ** 2
            # The contact shadow takes the lamps' light first: what is left is the warmer
            # bounced light.
            factor = 1.0 - SHADOW_DEPTH * np.exp(-r2)[None, :] * self._contact_weight[:, None]
            planes[:, ground] *= factor.astype(np.float32)
        t, normal = intersect_sphere(o, dw, centre, radius)
        closer = t < depth[window]
        if closer.any():
            depth[window][closer] = t[closer]
            material[window][closer] = Material.BALL
            shaded = self.albedo[Material.BALL][:, None] * _shade(normal[closer])
            planes[:, closer] = shaded
            # A net in front of the ball (seen through the goal's side) covers it again; only
            # a net whose pixels reach the ball's window can.
            for net, seen in zip(self._nets, self._windows(pose, self._net_corners), strict=True):
                if seen is None or not all(
                    a.start < b.stop and b.start < a.stop for a, b in zip(seen, window, strict=True)
                ):
                    continue
                self._draw_net(net, o, dw, depth[window], material[window], planes, closer)
        return RenderResult(radiance, material, depth)
