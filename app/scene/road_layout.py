"""Where the road's camera and labels go: the view holds the whole road, and no label
ever covers another one or a vehicle.

Pure geometry on top of :mod:`app.scene.framing` (no viser). The camera looks along the road
from behind the start (:data:`VIEW_DIRECTION`): the dashboard's 3D canvas sits between
two docked panels and is taller than wide at laptop sizes, and a road running up the
canvas gets 3–5 times the lane width on screen of one running across it. The labels
are laid out in the screen space of that camera, then put into the world where they
appear there:

- a **readout** per lane (case, speed, regenerated energy so far) below the start of
  the road, under its lane in the lanes' order. Where the lanes are narrower on screen
  than a readout (a long road), the readouts spread out about their middle
  (:func:`app.scene.framing.spread`), in two staggered rows if one is wider than the view;
  a leader line in the case's colour joins each readout to its lane, and the leaders
  of the second row pass through the gaps of the first;
- the **stop-line label** above the end of the road;
- the **distance marks** right of the road's near edge: the finest spacing whose labels
  keep apart, and a mark is dropped where it would meet another label.

No label may enter the *keep-out* region: the projection of the road's box up to the
top of a vehicle and its force arrows, which holds every vehicle at every playback
time. A label's size is a fixed fraction of the canvas height (:data:`EM_FRACTION`),
so the whole layout depends on the view (pose, field of view, aspect) only, never on
pixels; the scene gives each label the world height that projects to that size
(viser's ``font_size_mode="scene"``).

:func:`frame_road` finds the closest camera along :data:`VIEW_DIRECTION` that holds
the road *and* its labels inside the visible rectangle of the canvas: a few rounds of
"lay out the labels for this view, then frame the road's box and every label's
rectangle" (:func:`app.scene.framing.fit_position`, exact for a given layout).
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from recs_model import catalogue

from .framing import (
    FULL_CANVAS,
    CameraPose,
    Rect,
    View,
    convex_hull,
    fit_position,
    ground_look_at,
    polygon_x_range,
    polygon_y_range,
    rect_hits_polygon,
    segments_hit_rects,
    spread,
)

CASE_NAMES = catalogue.case_names()
LANE_WIDTH_M = 3.5
ROAD_BEFORE_START_M = 8.0
ROAD_AFTER_STOP_M = 10.0
ROAD_EDGE_M = 0.5
"""Asphalt beyond the outer lane lines [m]."""
TICK_INNER_M, TICK_OUTER_M = 0.3, 1.6
"""A distance mark runs from this far beyond the outer lane line to this far [m]."""
VEHICLE_TOP_M = 1.6
"""Top of a vehicle with its force arrows above the road [m] (the keep-out's height)."""
VEHICLE_REAR_M, VEHICLE_FRONT_M, VEHICLE_HALF_WIDTH_M = 1.2, 1.5, 0.75
"""Extent of a vehicle about its reference point [m] (``assets/vehicle.json``, rounded up)."""
MARK_SPACINGS_M = (5.0, 10.0, 20.0, 25.0, 50.0, 100.0)
GROUND_Z_M = 0.02
"""Height of the leader lines and labels laid on the ground [m] (above the asphalt)."""

VIEW_DIRECTION = (-0.62, 0.0, 0.78)
"""From the scene towards the camera: straight behind the start, raised by ~51°. (Off
to one side, the road would lean and leave a corner of the canvas empty.)"""
VIEW_FOV_RAD = math.radians(45.0)
"""Vertical field of view the dashboard gives its camera: less perspective than
viser's 75°, so that the far end of the road is not much narrower than the start."""
EM_FRACTION = 0.019
"""Font size (em) of every label, as a fraction of the canvas height [–] (14 px on a
720 px canvas)."""
LINE_EM = 1.2
"""Line height [em]; the fonts of the browser's label stack measure 1.12–1.17."""
PAD_EM = 0.2 * LINE_EM
"""viser's padding of a label's background, around the text [em]."""
GAP_EM = 0.4
"""Least space between two labels, or a label and the keep-out region [em]."""
LEADER_EM = 1.0
"""Least length of a readout's leader line [em]."""
READOUT_SPEED_TEMPLATE, READOUT_ENERGY_TEMPLATE = "000.0", "000.00"
"""The widest numbers a readout holds: its size is reserved for them."""
BLOCKED_NOTE = "not\ncomputed"

# Advance widths [em] of DejaVu Sans, rounded up: the widest of the fonts the browser's
# label stack resolves to (Liberation Sans, as measured in chromium, is ~10 % narrower;
# SF Pro and Segoe UI in between). Other characters count as 0.75 em, or 1.0 em (wide).
_CHAR_EM = {**dict.fromkeys("0123456789", 0.64), " ": 0.32, ".": 0.32, ",": 0.32,
            ":": 0.34, ";": 0.34, "/": 0.34, "=": 0.84, "*": 0.5, "–": 0.5, "-": 0.37,
            "(": 0.4, ")": 0.4, "a": 0.62, "b": 0.64, "c": 0.55, "d": 0.64, "e": 0.62,
            "f": 0.36, "g": 0.64, "h": 0.64, "i": 0.28, "j": 0.28, "k": 0.58, "l": 0.28,
            "m": 0.98, "n": 0.64, "o": 0.62, "p": 0.64, "q": 0.64, "r": 0.42, "s": 0.53,
            "t": 0.4, "u": 0.64, "v": 0.6, "w": 0.82, "x": 0.6, "y": 0.6, "z": 0.53,
            "I": 0.3, "J": 0.3, "M": 0.87, "W": 0.99}
_WIDE = set("@%")


def text_width_em(line: str) -> float:
    """Width of one line of label text [em], an upper estimate for the label font."""
    width = 0.0
    for char in line:
        if char in _CHAR_EM:
            width += _CHAR_EM[char]
        elif char in _WIDE:
            width += 1.0
        else:
            width += 0.75
    return width


def label_size_em(text: str) -> tuple[float, float]:
    """(width, height) [em] of a label's background: its widest line and its lines,
    plus viser's padding."""
    lines = text.split("\n")
    return (max(text_width_em(line) for line in lines) + PAD_EM,
            len(lines) * LINE_EM + PAD_EM)


def lane_y_m(index: int, lanes: int = len(CASE_NAMES)) -> float:
    """Lateral position of lane ``index`` (0 = leftmost, case A) [m]."""
    return ((lanes - 1) / 2.0 - index) * LANE_WIDTH_M


def mark_spacing(distance_m: float, max_marks: int = 12) -> float:
    """Spacing of the distance marks [m]: the finest that gives at most ``max_marks``."""
    for spacing in MARK_SPACINGS_M:
        if distance_m / spacing <= max_marks:
            return spacing
    return 10.0 ** math.ceil(math.log10(distance_m / max_marks))


def mark_spacings(distance_m: float, max_marks: int = 12) -> list[float]:
    """Candidate spacings of the distance marks, finest first [m]: from
    :func:`mark_spacing` on, then 1, 2, 2.5 and 5 times the powers of ten."""
    first = mark_spacing(distance_m, max_marks)
    out = [s for s in MARK_SPACINGS_M if s >= first]
    decade = 10.0 ** math.floor(math.log10(first))
    while len(out) < 12:
        for step in (1.0, 2.0, 2.5, 5.0):
            if step * decade > out[-1]:
                out.append(step * decade)
        decade *= 10.0
    return out


def mark_positions_m(distance_m: float, spacing_m: float) -> np.ndarray:
    """Distances of the marks [m]: from the start line, short of the stop line."""
    return np.arange(0.0, distance_m - 0.25 * spacing_m, spacing_m)


def readout_text(name: str, speed_mps: float | None = None,
                 energy_j: float | None = None, note: str | None = None) -> str:
    """The readout of a lane: case, speed [km/h] and regenerated energy so far [kWs];
    ``note`` instead of the numbers, or the case alone.

    Examples
    --------
    >>> print(readout_text("A", 8.3333, 18990.0))
    A
    30.0 km/h
    18.99 kWs
    """
    if speed_mps is not None and energy_j is not None:
        # (at standstill the simulated speed may dip to −1e-4: no "−0.0 km/h")
        return f"{name}\n{max(3.6 * speed_mps, 0.0):.1f} km/h\n{energy_j / 1e3:.2f} kWs"
    return name if note is None else f"{name}\n{note}"


def readout_template(name: str) -> str:
    """The widest text the readout of ``name`` can hold (its reserved size): the
    widest numbers, or the note of a lane that was not computed."""
    lines = [name, f"{READOUT_SPEED_TEMPLATE} km/h", f"{READOUT_ENERGY_TEMPLATE} kWs"]
    for i, note in enumerate(BLOCKED_NOTE.split("\n"), start=1):
        if text_width_em(note) > text_width_em(lines[i]):
            lines[i] = note
    return "\n".join(lines)


def stop_text(distance_m: float) -> str:
    return f"stop line X = {distance_m:.2f} m"


def mark_text(x_m: float) -> str:
    return f"{x_m:g} m"


def road_half_width_m(lanes: int) -> float:
    """Half the asphalt's width [m]."""
    return 0.5 * lanes * LANE_WIDTH_M + ROAD_EDGE_M


def keepout_corners(distance_m: float, lanes: int, reach_m: float = 0.0) -> np.ndarray:
    """The (8, 3) corners of the road's box up to the top of a vehicle [m]: every
    vehicle, at every time, is inside it.

    Parameters
    ----------
    distance_m : float
        Stop line X [m]; the road runs :data:`ROAD_AFTER_STOP_M` beyond it.
    lanes : int
        Number of lanes.
    reach_m : float
        The farthest a vehicle's front gets [m], should a case stop further than the
        road runs (a case whose X is free).
    """
    half = road_half_width_m(lanes)
    x_end = max(distance_m + ROAD_AFTER_STOP_M, reach_m)
    return np.array([(x, y, z) for x in (-ROAD_BEFORE_START_M, x_end)
                     for y in (-half, half) for z in (0.0, VEHICLE_TOP_M)])


def vehicle_sweep_corners(distance_m: float, lane_y: float) -> np.ndarray:
    """The (8, 3) corners of the box a vehicle of the lane at ``lane_y`` sweeps from
    its start to a little past the stop line [m]."""
    x_end = 1.02 * distance_m + VEHICLE_FRONT_M  # the closed loop stops within 1 % of X
    return np.array([(x, y, z) for x in (-VEHICLE_REAR_M, x_end)
                     for y in (lane_y - VEHICLE_HALF_WIDTH_M, lane_y + VEHICLE_HALF_WIDTH_M)
                     for z in (0.0, VEHICLE_TOP_M)])


@dataclass(frozen=True)
class PlacedLabel:
    """A label laid out on the canvas, and where it goes in the world.

    Attributes
    ----------
    text : str
        What it says (for a readout: its widest text, the reserved size).
    rect : Rect
        Its background on the canvas [NDC].
    owner : tuple of float
        The world point it belongs to (lane start, mark, stop line) [m]; the label is
        put at this point's depth, so that it stays near it when the view turns.
    anchor : str
        viser's anchor of the label: which point of its background is ``position``.
    position : tuple of float
        The label's world position [m].
    font_height_m : float
        Its em in world units [m] (viser's ``font_scene_height``).
    """

    text: str
    rect: Rect
    owner: tuple[float, float, float]
    anchor: str
    position: tuple[float, float, float]
    font_height_m: float


_ANCHOR_POINTS = {"center-right": lambda r: (r.x1, r.center[1]),
                  "center-left": lambda r: (r.x0, r.center[1]),
                  "top-center": lambda r: (r.center[0], r.y1),
                  "bottom-center": lambda r: (r.center[0], r.y0),
                  "center-center": lambda r: r.center}


def _ndc(view: View, point) -> tuple[float, float]:
    """NDC (x, y) of one world point."""
    ndc, _ = view.project(np.asarray(point, dtype=float))
    return float(ndc[0, 0]), float(ndc[0, 1])


def _on_ground(view: View, ndc_points, owners) -> np.ndarray:
    """World points (n, 3) seen at NDC ``ndc_points`` (n, 2): where their rays meet the
    plane :data:`GROUND_Z_M` (just above the grass and the asphalt, so that a leader
    line is not hidden under them), or as deep as their owner (``owners``: one world
    point, or one per point) where a ray runs above the horizon."""
    ndc = np.atleast_2d(np.asarray(ndc_points, dtype=float))
    _, owner_depth = view.project(owners)
    far = view.unproject(ndc, 1.0)  # the points one metre deep along their rays
    origin_z = float(view.pose.position[2])
    drop = origin_z - far[:, 2]  # height lost per metre of depth
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = np.where(drop > 1e-6, (origin_z - GROUND_Z_M) / drop, owner_depth)
    return view.unproject(ndc, depth)


def _place_all(view: View, items, em_ndc_y: float) -> list[PlacedLabel]:
    """Put labels into the world: ``items`` are (text, rect, owner, anchor), each label
    goes where its anchor point's ray meets the ground (see :func:`_on_ground`)."""
    if not items:
        return []
    anchors = [_ANCHOR_POINTS[anchor](rect) for _, rect, _, anchor in items]
    owners = np.array([owner for _, _, owner, _ in items], dtype=float)
    positions = _on_ground(view, anchors, owners)
    _, depths = view.project(positions)
    per_ndc = view.world_per_ndc_y(1.0)
    return [PlacedLabel(text=text, rect=rect, owner=tuple(float(v) for v in owner),
                        anchor=anchor, position=tuple(float(v) for v in position),
                        font_height_m=float(em_ndc_y * per_ndc * float(depth)))
            for (text, rect, owner, anchor), position, depth
            in zip(items, positions, depths, strict=True)]


@dataclass(frozen=True)
class RoadLayout:
    """The labels of the road for one view; see the module docstring.

    Attributes
    ----------
    view : View
        The camera the layout was made for.
    distance_m : float
        Stop line X [m].
    lanes : tuple of str
        The cases on the road, in lane order.
    readouts : dict
        Per lane, its readout.
    stop : PlacedLabel
        The stop line's label.
    marks : tuple of PlacedLabel
        The labelled distance marks (a mark in another label's way is dropped).
    mark_spacing_m : float
        Spacing of the marks' ticks [m].
    reach_m : float
        The farthest a vehicle's front gets [m] (see :func:`keepout_corners`).
    leaders : dict
        Per lane, the polyline (m, 3) from the start of its lane to its readout [m].
    keepout : ndarray
        The keep-out region's outline on the canvas (k, 2) [NDC].
    """

    view: View
    distance_m: float
    lanes: tuple[str, ...]
    readouts: dict[str, PlacedLabel]
    stop: PlacedLabel
    marks: tuple[PlacedLabel, ...]
    mark_spacing_m: float
    reach_m: float = 0.0
    leaders: dict[str, np.ndarray] = field(default_factory=dict)
    keepout: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def labels(self) -> list[tuple[str, PlacedLabel]]:
        """Every label, as (kind:key, label)."""
        out = [(f"readout:{name}", label) for name, label in self.readouts.items()]
        out.append(("stop", self.stop))
        out += [(f"mark:{label.text}", label) for label in self.marks]
        return out

    def problems(self, window: Rect = FULL_CANVAS) -> list[str]:
        """What is wrong with this layout in ``window`` (empty: nothing): the road or a
        label outside it, two labels overlapping, a label on the road (where the
        vehicles drive), a leader line across a label."""
        out = []
        if not road_in_view(self.view, self.distance_m, len(self.lanes), self.reach_m,
                            window):
            out.append("the road is not inside the view")
        labels = self.labels()
        for key, label in labels:
            if not label.rect.inside(window):
                out.append(f"{key} is outside the view")
            if rect_hits_polygon(label.rect, self.keepout):
                out.append(f"{key} is on the road")
        for i, (key_a, a) in enumerate(labels):
            for key_b, b in labels[i + 1:]:
                if a.rect.overlaps(b.rect):
                    out.append(f"{key_a} overlaps {key_b}")
        if self.leaders:
            rects = [label.rect for _, label in labels]
            for name, line in self.leaders.items():
                points, _ = self.view.project(line)
                hits = segments_hit_rects(points[:-1], points[1:], rects).any(axis=0)
                out += [f"the leader of {name} crosses {key}"
                        for (key, _), hit in zip(labels, hits, strict=True)
                        if hit and key != f"readout:{name}"]
        return out


def road_in_view(view: View, distance_m: float, lanes: int, reach_m: float = 0.0,
                 window: Rect = FULL_CANVAS) -> bool:
    """Whether the road's keep-out box (see :func:`keepout_corners`) lies in front of
    ``view`` and inside ``window`` [NDC]: the first thing a layout needs."""
    ndc, depth = view.project(keepout_corners(distance_m, lanes, reach_m))
    return bool(np.all(depth > 0)) and Rect(*ndc.min(axis=0), *ndc.max(axis=0)).inside(window)


def layout_road(view: View, distance_m: float, lanes: Sequence[str],
                window: Rect = FULL_CANVAS, clip: bool = True,
                reach_m: float = 0.0) -> RoadLayout:
    """Lay out the road's labels for ``view`` (see the module docstring).

    Parameters
    ----------
    view : View
        The camera.
    distance_m : float
        Stop line X [m].
    lanes : sequence of str
        The cases on the road, in lane order (lane 0 leftmost).
    window : Rect
        The visible part of the canvas [NDC]; the readouts are kept inside it.
    clip : bool
        Drop the marks whose labels leave ``window`` (without: keep them, for
        :func:`frame_road` to make room for them).
    reach_m : float
        The farthest a vehicle's front gets [m] (see :func:`keepout_corners`).
    """
    lanes = tuple(lanes)
    n = len(lanes)
    em_y = 2.0 * EM_FRACTION
    em_x = em_y / view.aspect
    gap_x, gap_y = GAP_EM * em_x, GAP_EM * em_y
    keepout_ndc, _ = view.project(keepout_corners(distance_m, n, reach_m))
    hull = convex_hull(keepout_ndc)

    readouts, leaders = _readouts(view, hull, lanes, em_x, em_y, window)

    # The stop line's label, above the end of the road (the keep-out's top).
    text = stop_text(distance_m)
    w_em, h_em = label_size_em(text)
    stop_w, stop_h = w_em * em_x, h_em * em_y
    cx, _ = _ndc(view, (distance_m + ROAD_AFTER_STOP_M, 0.0, 0.0))
    cx = min(max(cx, window.x0 + 0.5 * stop_w), window.x1 - 0.5 * stop_w)
    span = polygon_y_range(hull, cx - 0.5 * stop_w - gap_x, cx + 0.5 * stop_w + gap_x)
    y0 = (span[1] if span is not None else hull[:, 1].max()) + gap_y
    stop_rect = Rect(cx - 0.5 * stop_w, y0, cx + 0.5 * stop_w, y0 + stop_h)

    # The distance marks, right of the near (−Y) edge; a mark in another label's way, or
    # whose label a leader line crosses, is dropped.
    spacing, marks = _marks(view, hull, distance_m, n, em_x, em_y, gap_x, gap_y)
    taken = [label.rect for label in readouts.values()] + [stop_rect]
    marks = [m for m in marks if (m[1].inside(window) or not clip)
             and not any(m[1].overlaps(rect, gap_y) for rect in taken)]
    if marks and leaders:
        paths = [view.project(line)[0] for line in leaders.values()]
        starts = np.vstack([path[:-1] for path in paths])
        ends = np.vstack([path[1:] for path in paths])
        grown = [m[1].shrunk(1.0 + GAP_EM) for m in marks]
        hits = segments_hit_rects(starts, ends, grown)
        marks = [m for m, hit in zip(marks, hits.any(axis=0), strict=True) if not hit]
    stop, *placed = _place_all(
        view, [(text, stop_rect, (distance_m + ROAD_AFTER_STOP_M, 0.0, VEHICLE_TOP_M),
                "bottom-center"), *marks], em_y)
    return RoadLayout(view=view, distance_m=distance_m, lanes=lanes, readouts=readouts,
                      stop=stop, marks=tuple(placed), mark_spacing_m=spacing, reach_m=reach_m,
                      leaders=leaders, keepout=hull)


def _readouts(view, hull, lanes, em_x, em_y, window):
    """(readouts, leaders): one or two staggered rows of readouts below the road."""
    n = len(lanes)
    width_em, height_em = max(label_size_em(readout_template(name)) for name in lanes)
    # Smaller type where even two staggered rows of readouts, spread out as far as they
    # go, would be wider than the view (many lanes on a narrow canvas).
    widest = (0.5 * (n - 1) * (width_em + GAP_EM) + width_em) * em_x
    if widest > window.width:
        em_x, em_y = (window.width / widest) * em_x, (window.width / widest) * em_y
    gap_x, gap_y = GAP_EM * em_x, GAP_EM * em_y
    w, h = width_em * em_x, height_em * em_y
    owners = np.array([(-ROAD_BEFORE_START_M + 0.2, lane_y_m(i, n), GROUND_Z_M)
                       for i in range(n)])
    desired, _ = view.project(owners)
    order = np.argsort(desired[:, 0], kind="stable")  # left to right on screen
    for rows in (1, 2):
        xs = np.empty(n)
        xs[order] = -spread(-desired[order, 0], (w + gap_x) / rows)
        low, high = xs.min() - 0.5 * w, xs.max() + 0.5 * w
        if low < window.x0:
            xs += window.x0 - low
        elif high > window.x1:
            xs -= high - window.x1
        if high - low <= window.width:
            break
    row_of = np.empty(n, dtype=int)
    row_of[order] = np.arange(n) % rows
    # The first row's top clears the keep-out below every readout, by a leader's length.
    bottoms = []
    for x in xs:
        span = polygon_y_range(hull, x - 0.5 * w - gap_x, x + 0.5 * w + gap_x)
        bottoms.append(span[0] if span is not None else hull[:, 1].min())
    top = min(bottoms) - gap_y - LEADER_EM * em_y
    row_tops = [top - row_of[i] * (h + gap_y) for i in range(n)]
    labels = _place_all(view, [(readout_template(name),
                                Rect(xs[i] - 0.5 * w, row_tops[i] - h, xs[i] + 0.5 * w,
                                     row_tops[i]), owners[i], "top-center")
                               for i, name in enumerate(lanes)], em_y)
    # From the lane's start to the readout; a second-row leader first drops to just
    # above the first row, then straight down through the gap between two readouts.
    bends = [point for i in range(n)
             for point in ((xs[i], top + 0.5 * LEADER_EM * em_y), (xs[i], row_tops[i]))]
    grounded = _on_ground(view, bends, np.repeat(owners, 2, axis=0))
    readouts = dict(zip(lanes, labels, strict=True))
    leaders = {name: np.vstack([owners[i], grounded[2 * i:2 * i + 2]])
               for i, name in enumerate(lanes)}
    return readouts, leaders


def _marks(view, hull, distance_m, lanes, em_x, em_y, gap_x, gap_y):
    """(spacing [m], labels) of the finest mark spacing whose labels keep apart; each
    label as (text, rect, owner, anchor), for :func:`_place_all`."""
    mark_y = -(0.5 * lanes * LANE_WIDTH_M + TICK_OUTER_M)
    labels: list = []
    for spacing in mark_spacings(distance_m):
        xs = mark_positions_m(distance_m, spacing)
        owners = np.column_stack([xs, np.full(xs.size, mark_y), np.zeros(xs.size)])
        centres, _ = view.project(owners) if xs.size else (np.zeros((0, 2)), None)
        labels = []
        for x, owner, (cx, cy) in zip(xs, owners, centres, strict=True):
            text = mark_text(float(x))
            w_em, h_em = label_size_em(text)
            w, h = w_em * em_x, h_em * em_y
            cx, cy = float(cx), float(cy)
            span = polygon_x_range(hull, cy - 0.5 * h - gap_y, cy + 0.5 * h + gap_y)
            x0 = max(cx, span[1] if span is not None else cx) + gap_x
            labels.append((text, Rect(x0, cy - 0.5 * h, x0 + w, cy + 0.5 * h),
                           tuple(float(v) for v in owner), "center-left"))
        if not any(a[1].overlaps(b[1], gap_y) for a, b in itertools.pairwise(labels)):
            return spacing, labels
    return spacing, []


def _fit_bounds(layout: RoadLayout | None, distance_m: float, lanes: Sequence[str],
                window: Rect, aspect: float,
                reach_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points and their NDC bounds for :func:`fit_position`: the road's keep-out box in
    ``window``, and each label's owner where its rectangle stays inside ``window``.

    Without a layout yet, room is kept below for two rows of readouts, on the right for
    a mark's label and above for the stop label."""
    corners = keepout_corners(distance_m, len(lanes), reach_m)
    points = [corners]
    lower = [np.tile((window.x0, window.y0), (len(corners), 1))]
    upper = [np.tile((window.x1, window.y1), (len(corners), 1))]
    if layout is None:
        em_y = 2.0 * EM_FRACTION
        em_x = em_y / aspect
        readout_h = max(label_size_em(readout_template(name))[1] for name in lanes)
        mark_w = label_size_em(mark_text(float(int(distance_m))))[0]  # about the widest
        line = LINE_EM + PAD_EM + GAP_EM
        lower[0] = lower[0] + (0.0, (2 * readout_h + 2 * GAP_EM + LEADER_EM) * em_y)
        upper[0] = upper[0] - ((mark_w + GAP_EM) * em_x, line * em_y)
    else:
        for _key, label in layout.labels():
            ox, oy = _ndc(layout.view, label.owner)
            r = label.rect
            points.append(np.array([label.owner]))
            lower.append(np.array([[window.x0 - (r.x0 - ox), window.y0 - (r.y0 - oy)]]))
            upper.append(np.array([[window.x1 - (r.x1 - ox), window.y1 - (r.y1 - oy)]]))
    return np.vstack(points), np.vstack(lower), np.vstack(upper)


def frame_road(distance_m: float, lanes: Sequence[str], fov_rad: float, aspect: float,
               window: Rect | None = None, margin: float = 0.94, direction=VIEW_DIRECTION,
               rounds: int = 4, reach_m: float = 0.0) -> tuple[CameraPose, RoadLayout]:
    """The closest view along ``direction`` that holds the road, from behind the start
    to past the stop line, with all its labels; and the labels' layout for it.

    Parameters
    ----------
    distance_m : float
        Stop line X [m].
    lanes : sequence of str
        The cases on the road, in lane order.
    fov_rad, aspect : float
        The camera's vertical field of view [rad] and the canvas' width/height.
    window : Rect, optional
        The part of the canvas not covered by anything [NDC]; the whole canvas by
        default.
    margin : float
        Fraction of ``window`` (about its centre) the road and labels may fill.
    direction : array_like
        From the scene towards the camera.
    rounds : int
        Rounds of layout and framing (each frames the previous round's layout exactly).
    reach_m : float
        The farthest a vehicle's front gets [m] (see :func:`keepout_corners`).

    Returns
    -------
    CameraPose, RoadLayout
        The view, and the layout of the labels in it (the last round without problems,
        else the last round).
    """
    lanes = tuple(lanes)
    window = (window or FULL_CANVAS).shrunk(margin)
    forward = -np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    corners = keepout_corners(distance_m, len(lanes), reach_m)
    layout = best = None
    for _ in range(max(1, rounds)):
        position = fit_position(*_fit_bounds(layout, distance_m, lanes, window, aspect,
                                             reach_m), direction, fov_rad, aspect)
        if position is None:  # the labels cannot fit: frame the road alone
            position = fit_position(corners, (window.x0, window.y0), (window.x1, window.y1),
                                    direction, fov_rad, aspect)
        if position is None:
            raise ValueError(f"no view along {direction} holds the road in {window}")
        depth_m = float(np.mean((corners - position) @ forward))
        pose = CameraPose(position=tuple(float(v) for v in position),
                          look_at=ground_look_at(position, direction, depth_m))
        view = View(pose, fov_rad, aspect)
        final = layout_road(view, distance_m, lanes, window, reach_m=reach_m)
        if not final.problems(window):
            best = final
        layout = layout_road(view, distance_m, lanes, window, clip=False, reach_m=reach_m)
    chosen = best or final
    return chosen.view.pose, chosen


FRAME_STEP = 1.04
"""Ratio between neighbouring stop-line distances of :func:`shared_framing`."""


@functools.lru_cache(maxsize=2048)
def _framing_of(step: int, lanes: tuple[str, ...], fov_rad: float, aspect_cent: int,
                reach_step: int) -> View:
    _, layout = frame_road(FRAME_STEP ** step, lanes, fov_rad, aspect_cent / 100.0,
                           reach_m=FRAME_STEP ** reach_step if reach_step else 0.0)
    return layout.view


def _reach_that_counts(distance_m: float, reach_m: float) -> float:
    """``reach_m``, or 0 where the road runs past it anyway (the keep-out box ends at
    ``max(X + ROAD_AFTER_STOP_M, reach)``): the same layout, one cache entry."""
    return reach_m if reach_m > distance_m + ROAD_AFTER_STOP_M else 0.0


def checked_layout(view: View, distance_m: float, lanes: Sequence[str],
                   reach_m: float = 0.0) -> tuple[RoadLayout, tuple[str, ...]]:
    """:func:`layout_road` on the whole canvas and its :meth:`RoadLayout.problems`, from a
    cache that every session shares (read-only results).

    The views come from :func:`shared_framing`'s grid, so sessions at the same X (the
    defaults, a preset, a round number) lay out the same road once.
    """
    return _checked_layout(view, distance_m, tuple(lanes),
                           _reach_that_counts(distance_m, reach_m))


@functools.lru_cache(maxsize=1024)
def _checked_layout(view: View, distance_m: float, lanes: tuple[str, ...],
                    reach_m: float) -> tuple[RoadLayout, tuple[str, ...]]:
    layout = layout_road(view, distance_m, lanes, reach_m=reach_m)
    return layout, tuple(layout.problems(FULL_CANVAS))


def shared_framing(distance_m: float, lanes: Sequence[str], fov_rad: float, aspect: float,
                   reach_m: float = 0.0) -> tuple[CameraPose, RoadLayout]:
    """:func:`frame_road`, from a cache that every session shares.

    Framing costs ~60 ms of CPU (four linear programmes), paid on every refit; fifty
    sessions changing X would spend most of the server on it. The view is framed for
    the stop line and reach rounded *up* to a :data:`FRAME_STEP` grid (so it holds more
    road than asked, by under 4 %) and the aspect to 0.01, and the labels are then laid
    out for the exact X; where that layout has problems the exact framing is used.
    """
    lanes = tuple(lanes)
    reach_m = _reach_that_counts(distance_m, reach_m)
    step = max(0, math.ceil(math.log(max(distance_m, 1e-3)) / math.log(FRAME_STEP) - 1e-9))
    reach_step = (max(1, math.ceil(math.log(reach_m) / math.log(FRAME_STEP) - 1e-9))
                  if reach_m > 1.0 else 0)
    view = _framing_of(step, lanes, round(fov_rad, 6), round(100 * aspect), reach_step)
    view = View(view.pose, fov_rad, aspect)
    layout, problems = checked_layout(view, distance_m, lanes, reach_m)
    if problems:
        return frame_road(distance_m, lanes, fov_rad, aspect, reach_m=reach_m)
    return view.pose, layout
