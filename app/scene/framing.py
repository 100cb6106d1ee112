"""Camera maths of the 3D scene: projection, framing and screen-space rectangles.

Pure geometry, no viser: a :class:`View` is a perspective camera as the browser draws it
(three.js: vertical field of view, width/height aspect, the camera's up towards world
+Z), and everything here is in its normalised device coordinates (NDC): x to the right
and y up, both from −1 to 1 across the canvas.

For a camera at ``c`` with unit axes right ``r``, up ``u`` and forward ``f``, a world
point ``p`` lies at depth ``d = f·(p − c)`` and projects to

.. math:: x = \\frac{r·(p − c)}{d \\tan(φ/2)\\,a}, \\qquad y = \\frac{u·(p − c)}{d \\tan(φ/2)}

(φ the vertical field of view, a the aspect). With the orientation fixed, "``p`` lies
right of ``x = b``" is ``(r − b a \\tan(φ/2) f)·(p − c) ≥ 0``: linear in ``c``. Framing a
set of points into a rectangle of the canvas (each point with a rectangle of its own,
e.g. shrunk by the label it carries) is therefore a linear programme in the camera
position, solved exactly by :func:`fit_position`: the camera comes as close as the
rectangles allow, and an off-centre rectangle (part of the canvas covered) simply
shifts it sideways — the look-at point is off the scene's centre then.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

WORLD_UP = (0.0, 0.0, 1.0)
NEAR_M = 1.0
"""Closest a framed point may be to the camera, along its view direction [m]."""


@dataclass(frozen=True)
class CameraPose:
    """A viewpoint: camera position, the point looked at, and the up direction [m]."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float] = WORLD_UP


def view_axes(direction) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up) unit vectors of a camera that looks along ``-direction``.

    ``direction`` points from the scene towards the camera; it must not be vertical.
    The camera is level (no roll): right is horizontal, up lies in the vertical plane
    of the view, as three.js' ``lookAt`` with world up +Z makes it.
    """
    bx, by, bz = (float(v) for v in direction)
    norm = math.sqrt(bx * bx + by * by + bz * bz)
    fx, fy, fz = -bx / norm, -by / norm, -bz / norm
    horizontal = math.hypot(fx, fy)  # forward × (0, 0, 1) = (fy, −fx, 0)
    if horizontal < 1e-9:
        raise ValueError("a view direction must not be vertical")
    rx, ry = fy / horizontal, -fx / horizontal
    # up = right × forward
    return (np.array([fx, fy, fz]), np.array([rx, ry, 0.0]),
            np.array([ry * fz, -rx * fz, rx * fy - ry * fx]))


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle of the canvas in NDC (x0 ≤ x1, y0 ≤ y1)."""

    x0: float
    y0: float
    x1: float
    y1: float

    @classmethod
    def around(cls, cx: float, cy: float, width: float, height: float) -> Rect:
        """The rectangle of size ``width`` × ``height`` centred on (cx, cy)."""
        return cls(cx - 0.5 * width, cy - 0.5 * height, cx + 0.5 * width, cy + 0.5 * height)

    @property
    def center(self) -> tuple[float, float]:
        return 0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1)

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    def shifted(self, dx: float = 0.0, dy: float = 0.0) -> Rect:
        return Rect(self.x0 + dx, self.y0 + dy, self.x1 + dx, self.y1 + dy)

    def shrunk(self, fraction: float) -> Rect:
        """The rectangle scaled by ``fraction`` about its centre."""
        cx, cy = self.center
        return Rect.around(cx, cy, self.width * fraction, self.height * fraction)

    def overlaps(self, other: Rect, gap: float = 0.0) -> bool:
        """Whether the two rectangles come closer than ``gap`` on both axes."""
        return (self.x0 < other.x1 + gap and other.x0 < self.x1 + gap
                and self.y0 < other.y1 + gap and other.y0 < self.y1 + gap)

    def inside(self, other: Rect, tol: float = 1e-9) -> bool:
        """Whether this rectangle lies within ``other``."""
        return (self.x0 >= other.x0 - tol and self.x1 <= other.x1 + tol
                and self.y0 >= other.y0 - tol and self.y1 <= other.y1 + tol)


FULL_CANVAS = Rect(-1.0, -1.0, 1.0, 1.0)


@dataclass(frozen=True)
class View:
    """A perspective camera: pose, vertical field of view [rad] and aspect (w/h)."""

    pose: CameraPose
    fov_rad: float
    aspect: float

    def __post_init__(self) -> None:
        # Derived once per view (a layout projects a few hundred points through it). Not a
        # functools.cached_property: in Python 3.11 that takes one lock shared by every
        # instance, and fifty sessions laying out their roads would queue on it.
        axes = view_axes(np.subtract(self.pose.position, self.pose.look_at))
        object.__setattr__(self, "_axes", axes)
        object.__setattr__(self, "_basis", np.column_stack(axes))  # (3, 3): f, r, u
        object.__setattr__(self, "_origin", np.asarray(self.pose.position, dtype=float))

    @property
    def tan_half_fov(self) -> float:
        return math.tan(0.5 * self.fov_rad)

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(forward, right, up) of the camera."""
        return self._axes

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """NDC (n, 2) and depth (n,) [m] of world points (n, 3)."""
        points = np.asarray(points, dtype=float)
        if points.ndim == 1:
            points = points[None, :]
        cam = (points - self._origin) @ self._basis  # (depth, right, up) per point
        depth = cam[:, 0]
        ty = self.tan_half_fov
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = cam[:, 1:] / (depth * ty)[:, None]
        ndc[:, 0] /= self.aspect
        return ndc, depth

    def unproject(self, ndc, depth) -> np.ndarray:
        """World points (n, 3) at NDC ``ndc`` (n, 2) and ``depth`` (n,) [m]."""
        ndc = np.atleast_2d(np.asarray(ndc, dtype=float))
        depth = np.broadcast_to(np.asarray(depth, dtype=float), (ndc.shape[0],))
        ty = self.tan_half_fov
        cam = np.empty((ndc.shape[0], 3))
        cam[:, 0] = depth
        cam[:, 1] = ndc[:, 0] * depth * ty * self.aspect
        cam[:, 2] = ndc[:, 1] * depth * ty
        return self._origin + cam @ self._basis.T

    def world_per_ndc_y(self, depth_m: float) -> float:
        """World length [m] that one NDC unit of height spans at ``depth_m``."""
        return depth_m * self.tan_half_fov


def fit_position(points, lower, upper, direction, fov_rad: float, aspect: float,
                 near_m: float = NEAR_M) -> np.ndarray | None:
    """The closest camera position, looking along ``-direction``, that puts every point
    ``points[k]`` inside its own NDC rectangle ``lower[k]`` … ``upper[k]``.

    Parameters
    ----------
    points : array_like, (n, 3)
        World points [m].
    lower, upper : array_like, (n, 2) or (2,)
        Per point, the NDC corners (x, y) it must lie between.
    direction : array_like, (3,)
        From the scene towards the camera (need not be normalised).
    fov_rad, aspect : float
        Vertical field of view [rad] and width/height of the canvas.
    near_m : float
        Smallest depth of a point [m].

    Returns
    -------
    ndarray or None
        Camera position [m]; None when no position can satisfy every rectangle (a
        rectangle empty, or wider than the view allows).
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    n = points.shape[0]
    lower = np.broadcast_to(np.asarray(lower, dtype=float), (n, 2))
    upper = np.broadcast_to(np.asarray(upper, dtype=float), (n, 2))
    if np.any(lower >= upper):
        return None
    forward, right, up = view_axes(direction)
    ty = math.tan(0.5 * fov_rad)
    tx = ty * aspect
    rows, bounds = [], []
    # a·(p − c) ≤ 0  ⇔  −a·c ≤ −a·p, for each face of each point's frustum
    for axis, tan, k in ((right, tx, 0), (up, ty, 1)):
        a_upper = axis[None, :] - (upper[:, k] * tan)[:, None] * forward[None, :]
        rows.append(-a_upper)
        bounds.append(-np.einsum("ij,ij->i", a_upper, points))
        a_lower = axis[None, :] - (lower[:, k] * tan)[:, None] * forward[None, :]
        rows.append(a_lower)
        bounds.append(np.einsum("ij,ij->i", a_lower, points))
    rows.append(np.tile(forward, (n, 1)))  # f·(p − c) ≥ near
    bounds.append(points @ forward - near_m)
    a_ub, b_ub = np.vstack(rows), np.concatenate(bounds)
    free = [(None, None)] * 3
    closest = linprog(-forward, A_ub=a_ub, b_ub=b_ub, bounds=free, method="highs")
    if not closest.success:
        return None
    # At the closest distance the camera can usually still slide along one axis of the
    # image (the scene is too short for the view that way): centre it, one axis after
    # the other (the middle of a convex set's range stays inside the set).
    reach = float(forward @ closest.x)
    a_ub = np.vstack([a_ub, -forward])
    b_ub = np.append(b_ub, -(reach - 1e-6 * max(1.0, abs(reach))))
    a_eq, b_eq = [], []
    position = np.asarray(closest.x, dtype=float)
    for axis in (right, up):
        ends = []
        for sign in (1.0, -1.0):
            res = linprog(sign * axis, A_ub=a_ub, b_ub=b_ub, A_eq=np.array(a_eq) if a_eq
                          else None, b_eq=np.array(b_eq) if b_eq else None, bounds=free,
                          method="highs")
            if not res.success:
                return position
            ends.append(float(axis @ res.x))
        a_eq.append(axis)
        b_eq.append(0.5 * (ends[0] + ends[1]))
    res = linprog(-forward, A_ub=a_ub, b_ub=b_ub, A_eq=np.array(a_eq), b_eq=np.array(b_eq),
                  bounds=free, method="highs")
    return np.asarray(res.x, dtype=float) if res.success else position


def ground_look_at(position, direction, fallback_depth_m: float) -> tuple[float, float, float]:
    """Where the camera's view axis meets the ground z = 0 (the orbit pivot), or the
    point ``fallback_depth_m`` ahead when it looks level or up."""
    forward, _, _ = view_axes(direction)
    position = np.asarray(position, dtype=float)
    depth = -position[2] / forward[2] if forward[2] < -1e-6 else fallback_depth_m
    if not 0.0 < depth < 1e6:
        depth = fallback_depth_m
    return tuple(float(v) for v in position + depth * forward)


def convex_hull(points) -> np.ndarray:
    """Counter-clockwise convex hull (m, 2) of 2D points (Andrew's monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float)})
    if len(pts) <= 2:
        return np.array(pts)

    def half(seq):
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def rect_hits_polygon(rect: Rect, polygon, gap: float = 0.0) -> bool:
    """Whether ``rect`` (grown by ``gap``) and a convex polygon (m, 2) intersect
    (separating-axis test)."""
    poly = np.asarray(polygon, dtype=float)
    box = Rect(rect.x0 - gap, rect.y0 - gap, rect.x1 + gap, rect.y1 + gap)
    corners = np.array([(box.x0, box.y0), (box.x1, box.y0), (box.x1, box.y1),
                        (box.x0, box.y1)])
    if (poly[:, 0].max() <= box.x0 or poly[:, 0].min() >= box.x1
            or poly[:, 1].max() <= box.y0 or poly[:, 1].min() >= box.y1):
        return False
    for i in range(len(poly)):
        edge = poly[(i + 1) % len(poly)] - poly[i]
        normal = np.array([edge[1], -edge[0]])
        if np.dot(normal, normal) < 1e-24:
            continue
        side_poly = (poly - poly[i]) @ normal
        side_box = (corners - poly[i]) @ normal
        if side_box.min() >= side_poly.max() or side_box.max() <= side_poly.min():
            return False
    return True


def segment_hits_rect(a, b, rect: Rect) -> bool:
    """Whether the segment from ``a`` to ``b`` (NDC points) passes through the inside
    of ``rect`` (Liang–Barsky clipping; touching an edge does not count)."""
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, ax - rect.x0), (dx, rect.x1 - ax), (-dy, ay - rect.y0),
                 (dy, rect.y1 - ay)):
        if abs(p) < 1e-15:
            if q <= 0.0:
                return False
            continue
        t = q / p
        if p < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 >= t1:
            return False
    return t1 - t0 > 1e-9


def segments_hit_rects(starts, ends, rects: Sequence[Rect]) -> np.ndarray:
    """:func:`segment_hits_rect` of every segment ``starts[i]`` → ``ends[i]`` (n, 2)
    against every rectangle of ``rects`` (m): a boolean (n, m)."""
    a = np.asarray(starts, dtype=float).reshape(-1, 1, 2)
    d = np.asarray(ends, dtype=float).reshape(-1, 1, 2) - a
    r = np.array([(q.x0, q.y0, q.x1, q.y1) for q in rects], dtype=float).reshape(1, -1, 4)
    ps = np.stack([-d[..., 0], d[..., 0], -d[..., 1], d[..., 1]], axis=-1)
    qs = np.stack([a[..., 0] - r[..., 0], r[..., 2] - a[..., 0],
                   a[..., 1] - r[..., 1], r[..., 3] - a[..., 1]], axis=-1)
    ps = np.broadcast_to(ps, qs.shape)
    parallel = np.abs(ps) < 1e-15
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(parallel, 0.0, qs / np.where(parallel, 1.0, ps))
    t0 = np.max(np.where(~parallel & (ps < 0), t, 0.0), axis=-1)
    t1 = np.min(np.where(~parallel & (ps > 0), t, 1.0), axis=-1)
    outside = np.any(parallel & (qs <= 0.0), axis=-1)
    return ~outside & (t1 - t0 > 1e-9)


def polygon_x_range(polygon, y0: float, y1: float) -> tuple[float, float] | None:
    """(min x, max x) of a convex polygon within the horizontal band y0 ≤ y ≤ y1, or
    None when the band misses it."""
    return _band_range(np.asarray(polygon, dtype=float), y0, y1, axis=1)


def polygon_y_range(polygon, x0: float, x1: float) -> tuple[float, float] | None:
    """(min y, max y) of a convex polygon within the vertical band x0 ≤ x ≤ x1, or None
    when the band misses it."""
    return _band_range(np.asarray(polygon, dtype=float), x0, x1, axis=0)


def _band_range(poly: np.ndarray, lo: float, hi: float, axis: int):
    other = 1 - axis
    values = [p[other] for p in poly if lo <= p[axis] <= hi]
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        for level in (lo, hi):
            if (a[axis] - level) * (b[axis] - level) < 0:
                s = (level - a[axis]) / (b[axis] - a[axis])
                values.append(a[other] + s * (b[other] - a[other]))
    if not values:
        return None
    return min(values), max(values)


def spread(values, pitch: float) -> np.ndarray:
    """The closest positions to ``values`` (in their order, decreasing) that are at
    least ``pitch`` apart: least squares under ``y[i] − y[i+1] ≥ pitch``.

    Positions already far enough apart stay; a crowded group moves apart about its
    mean (pool-adjacent-violators on ``y[i] + i·pitch``).

    Examples
    --------
    >>> spread([1.0, 0.9, -1.0], 0.5).round(2).tolist()
    [1.2, 0.7, -1.0]
    """
    values = np.asarray(values, dtype=float)
    shifted = values + pitch * np.arange(values.size)  # must be non-increasing
    blocks: list[list[float]] = []  # [sum, count]
    for value in shifted:
        blocks.append([value, 1.0])
        while len(blocks) >= 2 and blocks[-2][0] / blocks[-2][1] < blocks[-1][0] / blocks[-1][1]:
            total, count = blocks.pop()
            blocks[-1][0] += total
            blocks[-1][1] += count
    fitted = np.concatenate([np.full(int(count), total / count) for total, count in blocks])
    return fitted - pitch * np.arange(values.size)
