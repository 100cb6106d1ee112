"""The 3D scene of one session: the road to the stop line and one vehicle per case.

Each case drives on its own lane, tinted with its colour from
:data:`recs_model.catalogue.CASES` and labelled with its letter. A vehicle moves by
its *simulated* position and its four wheels spin by the simulated wheel speeds, so the
lanes show how differently the cases stop. Nothing here is physics: the wheel angle is
the integral of the simulated ω, taken once per result (:class:`Kinematics`), and a frame
is an interpolation of those arrays at the playback time.

World frame: X along the road (driving direction), Y to the left, Z up, metres; the
origin is where each vehicle's reference point (on the ground below its centre of
gravity) starts braking.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid

from assets import asset_path, vehicle_geometry
from recs_model import SimResult, catalogue
from recs_model.figures import case_colors

CASE_NAMES = catalogue.case_names()
"""The cases on the road by default (the paper's six)."""
SCENE_CASES = catalogue.case_names(optimum=True)
"""Every case that can get a vehicle: the six, and the numerical optima when asked for."""
SLUGS = {spec.name: spec.slug for spec in catalogue.CASES}
ARROW_M_PER_N = 1.0 / 2500.0
"""Length of a force arrow over the vehicle [m per N of axle braking force]."""
ARROW_STEP_N = 100.0
"""An arrow is resized when its force changed by more than this (4 cm of arrow) [N]."""
REGEN_RGB = (40, 170, 70)
FRICTION_RGB = (215, 45, 35)
BLOCKED_RGB = (120, 120, 120)
LANE_WIDTH_M = 3.5
ROAD_BEFORE_START_M = 8.0
ROAD_AFTER_STOP_M = 10.0
ASPHALT_RGB = (72, 76, 82)
GROUND_RGB = (178, 188, 170)
LINE_RGB = (236, 236, 230)
STOP_RGB = (214, 40, 40)
MARK_SPACINGS_M = (5.0, 10.0, 20.0, 25.0, 50.0, 100.0)
# The ground and the road fill most of the view. A physically based material there costs
# ~0.3 s per frame in a software WebGL renderer (no GPU); a toon material looks the same
# on a flat surface and is several times cheaper.
FLAT_MATERIAL = "toon3"
# One size for every label: the browser rasterises a glyph atlas per label size.
LABEL_SCALE = 1.3


def hex_to_rgb(color: str) -> tuple[int, int, int]:
    """``"#636efa"`` -> ``(99, 110, 250)``."""
    color = color.lstrip("#")
    return int(color[0:2], 16), int(color[2:4], 16), int(color[4:6], 16)


def _srgb_to_linear(channel: float) -> float:
    # glTF colour factors are linear; the case colours are sRGB like the plots.
    return channel / 12.92 if channel <= 0.04045 else ((channel + 0.055) / 1.055) ** 2.4


def tint_glb(glb: bytes, material: str, color: str) -> bytes:
    """Copy of a GLB whose material ``material`` has base colour ``color`` (sRGB hex).

    Only the JSON chunk changes; the binary chunk is kept byte for byte. (A trimesh load
    and export would rewrite the whole file: colours rounded to 8 bits, node order and
    extras changed, normals dropped or added, and trimesh imported by the server.)

    Raises
    ------
    ValueError
        If ``glb`` is not a glTF 2.0 binary or has no material of that name.
    """
    magic, version, _ = struct.unpack_from("<III", glb, 0)
    json_len, json_type = struct.unpack_from("<II", glb, 12)
    if magic != 0x46546C67 or version != 2 or json_type != 0x4E4F534A:
        raise ValueError("not a glTF 2.0 binary file")
    gltf = json.loads(glb[20:20 + json_len])
    rest = glb[20 + json_len:]
    for entry in gltf.get("materials", []):
        if entry.get("name") == material:
            rgb = [_srgb_to_linear(c / 255.0) for c in hex_to_rgb(color)]
            pbr = entry.setdefault("pbrMetallicRoughness", {})
            alpha = pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])[3]
            pbr["baseColorFactor"] = [*rgb, alpha]
            break
    else:
        raise ValueError(f"GLB has no material named {material!r}")
    chunk = json.dumps(gltf, separators=(",", ":")).encode("utf-8")
    chunk += b" " * (-len(chunk) % 4)  # chunks are 4-byte aligned, padded with spaces
    total = 12 + 8 + len(chunk) + len(rest)
    return (struct.pack("<III", magic, version, total)
            + struct.pack("<II", len(chunk), json_type) + chunk + rest)


def mark_spacing(distance_m: float, max_marks: int = 12) -> float:
    """Spacing of the distance marks [m]: the finest that gives at most ``max_marks``."""
    for spacing in MARK_SPACINGS_M:
        if distance_m / spacing <= max_marks:
            return spacing
    return 10.0 ** math.ceil(math.log10(distance_m / max_marks))


def lane_y_m(index: int, lanes: int = len(CASE_NAMES)) -> float:
    """Lateral position of lane ``index`` (0 = leftmost, case A) [m]."""
    return ((lanes - 1) / 2.0 - index) * LANE_WIDTH_M


def _wheel_quaternions(angles_rad: np.ndarray) -> np.ndarray:
    """wxyz of rotations by ``angles_rad`` about +Y (the wheel's spin axis).

    A positive angle carries the top of the wheel towards +X, i.e. rolling forward.
    """
    half = 0.5 * np.asarray(angles_rad, dtype=float)
    quats = np.zeros((half.size, 4))
    quats[:, 0] = np.cos(half)
    quats[:, 2] = np.sin(half)
    return quats


def _same_pose(sent, pose) -> bool:
    """Whether ``pose`` (x, wheel wxyz, …) would look the same as the one ``sent``."""
    if sent is None:
        return False
    return abs(sent[0] - pose[0]) < 1e-4 and bool(np.allclose(sent[1], pose[1], atol=1e-5))


@dataclass(frozen=True)
class Kinematics:
    """What the scene needs of one simulated case, sampled as the simulation was.

    Attributes
    ----------
    time_s, position_m : ndarray
        Sample times and travelled distance [s, m].
    angle_front_rad, angle_rear_rad : ndarray
        Wheel rotation angles ∫ω dt [rad], zero at t = 0.
    """

    time_s: np.ndarray
    position_m: np.ndarray
    angle_front_rad: np.ndarray
    angle_rear_rad: np.ndarray
    forces_n: np.ndarray | None = None
    """(n, 4) braking forces of the axles [N], positive braking: regenerative front,
    friction front, regenerative rear, friction rear."""

    @classmethod
    def from_sim(cls, sim: SimResult, wheel_radius_m: float) -> Kinematics:
        """Integrate the wheel speeds once (trapezoid rule on the simulation's steps); the
        regenerative force of an axle is its two motors' torque over the wheel radius."""
        t = np.asarray(sim.time_s, dtype=float)
        forces = np.column_stack([
            -2.0 * sim["t_front_nm"] / wheel_radius_m, -2.0 * sim["f_friction_front_n"],
            -2.0 * sim["t_rear_nm"] / wheel_radius_m, -2.0 * sim["f_friction_rear_n"]])
        return cls(time_s=t, position_m=np.asarray(sim["position_m"], dtype=float),
                   angle_front_rad=cumulative_trapezoid(sim["omega_front_rad_s"], t,
                                                        initial=0.0),
                   angle_rear_rad=cumulative_trapezoid(sim["omega_rear_rad_s"], t,
                                                       initial=0.0),
                   forces_n=np.maximum(forces, 0.0))

    def forces_at(self, time_s: float) -> np.ndarray:
        """The four axle braking forces at ``time_s`` [N] (zeros without forces)."""
        if self.forces_n is None:
            return np.zeros(4)
        return np.array([np.interp(time_s, self.time_s, self.forces_n[:, j])
                         for j in range(4)])

    @property
    def duration_s(self) -> float:
        """Last sample time [s]."""
        return float(self.time_s[-1])

    def at(self, time_s: float) -> tuple[float, float, float]:
        """(position [m], front angle [rad], rear angle [rad]) at ``time_s``.

        Linear interpolation; held at the last sample after the end.
        """
        t = self.time_s
        return (float(np.interp(time_s, t, self.position_m)),
                float(np.interp(time_s, t, self.angle_front_rad)),
                float(np.interp(time_s, t, self.angle_rear_rad)))


@dataclass(frozen=True)
class CameraPose:
    """A viewpoint: camera position, the point looked at, and the up direction."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)


VIEW_DIRECTION = (-0.20, -0.58, 0.79)
"""From the scene towards the camera: right of the lanes, a little behind, raised."""


def overview_camera(distance_m: float, fov_rad: float, aspect: float,
                    lanes: int = len(CASE_NAMES), margin: float = 0.92) -> CameraPose:
    """The closest view along :data:`VIEW_DIRECTION` that holds every lane and the road
    from the start to the stop line.

    Parameters
    ----------
    distance_m : float
        Position of the stop line X [m].
    fov_rad, aspect : float
        The client's vertical field of view [rad] and width/height ratio.
    margin : float
        Fraction of the view the road may fill.
    """
    half_width = 0.5 * lanes * LANE_WIDTH_M
    # The lanes from just behind the start to past the stop line, with the distance
    # labels on the right-hand side and the vehicles' letters above them.
    corners = np.array([(x, y, z) for x in (-4.0, distance_m + 6.0)
                        for y in (-half_width - 4.0, half_width + 1.0) for z in (0.0, 2.2)])
    target = 0.5 * (corners.min(axis=0) + corners.max(axis=0))
    target[2] = 0.0
    back = np.asarray(VIEW_DIRECTION) / np.linalg.norm(VIEW_DIRECTION)
    forward = -back
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_v = math.tan(0.5 * fov_rad) * margin
    tan_h = tan_v * max(aspect, 1e-3)

    def fits(distance: float) -> bool:
        rel = corners - (target + distance * back)
        depth = rel @ forward
        if np.any(depth <= 0.1):
            return False
        return bool(np.all(np.abs(rel @ right) <= tan_h * depth)
                    and np.all(np.abs(rel @ up) <= tan_v * depth))

    near, far = 1.0, 5000.0
    for _ in range(40):  # bisection on the camera distance
        middle = 0.5 * (near + far)
        near, far = (near, middle) if fits(middle) else (middle, far)
    position = target + far * back
    return CameraPose(position=tuple(float(v) for v in position),
                      look_at=tuple(float(v) for v in target))


class RoadScene:
    """The road, the stop line and the six vehicles in one client's scene.

    Parameters
    ----------
    scene : viser.SceneApi
        ``client.scene``, so that every session has its own vehicles.
    """

    def __init__(self, scene) -> None:
        self._scene = scene
        # Lighting for machines without a GPU too (software WebGL): the cascaded sun's
        # shadows cost ~0.4 s a frame there and the image-based environment several
        # seconds at load, for little on a view of a road. A sky/ground hemisphere
        # light gives the paint its shading instead.
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.configure_environment_map(None)
        scene.add_light_hemisphere("/lights/sky", sky_color=(235, 240, 255),
                                   ground_color=(120, 112, 100), intensity=1.2)
        self._geometry = vehicle_geometry()
        self._road_nodes: list = []
        self._blocked_nodes: dict[str, list] = {}
        self._distance_m: float | None = None
        self._lanes: tuple[str, ...] = CASE_NAMES
        self._road_lanes = 0
        self._kinematics: dict[str, Kinematics] = {}
        self._visible: tuple[str, ...] = CASE_NAMES
        self._sent: dict[str, tuple] = {}
        self.vehicles: dict = {}
        self.wheels: dict = {}
        self.arrows: dict = {}
        self._arrow_forces: dict[str, np.ndarray] = {}
        self._build_vehicles()

    # -- static parts ------------------------------------------------------------------
    def lane_y_m(self, name: str) -> float:
        """Lateral position of the lane of case ``name`` [m] (left to right in order)."""
        lanes = self._lanes
        index = lanes.index(name) if name in lanes else len(lanes)
        return lane_y_m(index, max(len(lanes), 1))

    def _arrow_points(self, forces_n: np.ndarray) -> np.ndarray:
        """(4, 2, 3) arrows over the axles, pointing backwards (a braking force on the
        car), length ∝ force: regenerative (left) and friction (right) side by side."""
        height = self._geometry["height_m"] + 0.15
        xs = (self._geometry["front_axle_x_m"], self._geometry["rear_axle_x_m"])
        points = np.zeros((4, 2, 3), dtype=np.float32)
        for j, force in enumerate(forces_n):
            x = xs[j // 2]
            y = 0.22 if j % 2 == 0 else -0.22
            length = max(float(force) * ARROW_M_PER_N, 1e-3)
            points[j, 0] = (x, y, height)
            points[j, 1] = (x - length, y, height)
        return points

    def _build_vehicles(self) -> None:
        body = asset_path(self._geometry["files"]["body"]).read_bytes()
        wheel = asset_path(self._geometry["files"]["wheel"]).read_bytes()
        positions = self._geometry["wheel_positions"]
        # Order of the four wheel instances: front left, front right, rear left, rear right.
        self._wheel_offsets = np.array([positions[key] for key in (
            "front_left", "front_right", "rear_left", "rear_right")], dtype=float)
        colors = case_colors()
        arrow_colors = np.array([REGEN_RGB, FRICTION_RGB, REGEN_RGB, FRICTION_RGB],
                                dtype=np.uint8)
        for name in SCENE_CASES:
            path = f"/vehicles/{SLUGS[name]}"
            frame = self._scene.add_frame(path, show_axes=False,
                                          position=(0.0, self.lane_y_m(name), 0.0),
                                          visible=name in self._visible)
            self._scene.add_glb(f"{path}/body", tint_glb(body, "paint", colors[name]))
            # One batched node per vehicle: its four wheels in one message per frame.
            self.wheels[name] = self._scene.add_batched_glb(
                f"{path}/wheels", wheel, batched_wxyzs=_wheel_quaternions(np.zeros(4)),
                batched_positions=self._wheel_offsets, lod="off")
            self._scene.add_label(f"{path}/label", name,
                                  position=(0.2, 0.0, self._geometry["height_m"] + 0.45),
                                  anchor="bottom-center", font_screen_scale=LABEL_SCALE)
            # Braking force per axle: regenerative (green) and friction (red) arrows.
            self.arrows[name] = self._scene.add_arrows(
                f"{path}/forces", self._arrow_points(np.zeros(4)), arrow_colors,
                shaft_radius=0.05, head_radius=0.12, head_length=0.18, visible=False)
            self.vehicles[name] = frame
            self._sent[name] = (0.0, _wheel_quaternions(np.zeros(4)), np.zeros(4))

    def set_lanes(self, names: Iterable[str]) -> None:
        """Put the cases ``names`` on the road, one lane each, in this order."""
        names = tuple(names)
        if names == self._lanes:
            return
        self._lanes = names
        self._sent = {}  # every vehicle moves to its new lane at the next frame
        if self._distance_m is not None:
            distance, self._distance_m = self._distance_m, None
            self.build_road(distance)

    def set_blocked(self, reasons: Mapping[str, str]) -> None:
        """Grey out the lanes of the infeasible cases, each with its reason."""
        for name in set(self._blocked_nodes) - set(reasons):
            for node in self._blocked_nodes.pop(name):
                node.remove()
        length = (self._distance_m or 10.0) + ROAD_AFTER_STOP_M
        for name, reason in reasons.items():
            if name in self._blocked_nodes or name not in self._lanes:
                continue
            y = self.lane_y_m(name)
            slug = SLUGS[name]
            short = reason.split(";")[0]
            if len(short) > 90:
                short = short[:87] + "…"
            self._blocked_nodes[name] = [
                self._scene.add_box(f"/lanes/{slug}/blocked", color=BLOCKED_RGB,
                                    dimensions=(length, LANE_WIDTH_M * 0.9, 0.03),
                                    position=(0.5 * length - 2.0, y, 0.0), opacity=0.75,
                                    cast_shadow=False, material=FLAT_MATERIAL),
                self._scene.add_label(f"/lanes/{slug}/reason", f"{name} not computed: {short}",
                                      position=(1.0, y, 0.05), anchor="center-left",
                                      font_screen_scale=LABEL_SCALE * 0.8)]

    def build_road(self, distance_m: float) -> None:
        """(Re)draw the road, its distance marks and the stop line at ``distance_m``."""
        lanes = len(self._lanes)
        if (self._distance_m is not None and math.isclose(distance_m, self._distance_m)
                and lanes == self._road_lanes):
            return
        for node in self._road_nodes:
            node.remove()
        self._road_nodes = []
        self._distance_m = distance_m
        self._road_lanes = lanes
        add = self._road_nodes.append
        width = lanes * LANE_WIDTH_M
        x0, x1 = -ROAD_BEFORE_START_M, distance_m + ROAD_AFTER_STOP_M
        length = x1 - x0
        middle = 0.5 * (x0 + x1)
        scene = self._scene
        add(scene.add_box("/road/ground", color=GROUND_RGB,
                          dimensions=(length + 400.0, width + 400.0, 0.02),
                          position=(middle, 0.0, -0.03), cast_shadow=False,
                          material=FLAT_MATERIAL))
        add(scene.add_box("/road/asphalt", color=ASPHALT_RGB,
                          dimensions=(length, width + 1.0, 0.02),
                          position=(middle, 0.0, -0.01), cast_shadow=False,
                          material=FLAT_MATERIAL))

        segments = []
        # Solid edge lines and dashed lane dividers (3 m dash, 3 m gap).
        for y in (0.5 * width, -0.5 * width):
            segments.append(((x0, y, 0.005), (x1, y, 0.005)))
        for k in range(1, lanes):
            y = 0.5 * width - k * LANE_WIDTH_M
            for xs in np.arange(x0, x1 - 3.0, 6.0):
                segments.append(((xs, y, 0.005), (xs + 3.0, y, 0.005)))
        add(scene.add_line_segments("/road/lines", np.array(segments, dtype=np.float32),
                                    colors=LINE_RGB, thickness=0.12))

        spacing = mark_spacing(distance_m)
        ticks = []
        for x in np.arange(0.0, distance_m - 0.25 * spacing, spacing):
            ticks.append(((x, 0.5 * width + 0.3, 0.006), (x, 0.5 * width + 1.6, 0.006)))
            ticks.append(((x, -0.5 * width - 0.3, 0.006), (x, -0.5 * width - 1.6, 0.006)))
            add(scene.add_label(f"/road/marks/{x:g}", f"{x:g} m",
                                position=(x, -0.5 * width - 2.2, 0.0),
                                anchor="top-center", font_screen_scale=LABEL_SCALE))
        if ticks:
            add(scene.add_line_segments("/road/ticks", np.array(ticks, dtype=np.float32),
                                        colors=LINE_RGB, thickness=0.1))
        add(scene.add_box("/road/start_line", color=LINE_RGB, dimensions=(0.15, width, 0.012),
                          position=(0.0, 0.0, 0.0), cast_shadow=False))
        add(scene.add_box("/road/stop_line", color=STOP_RGB, dimensions=(0.4, width + 1.0, 0.014),
                          position=(distance_m, 0.0, 0.0), cast_shadow=False))
        # across the road from the distance marks, so that it never meets one of them
        add(scene.add_label("/road/stop_label", f"stop line X = {distance_m:.2f} m",
                            position=(distance_m, 0.5 * width + 1.2, 0.0),
                            anchor="bottom-center", font_screen_scale=LABEL_SCALE))

    # -- dynamic parts -----------------------------------------------------------------
    def set_results(self, kinematics: Mapping[str, Kinematics]) -> None:
        """Use new simulated cases (called before the next :meth:`draw`).

        The force arrows are hidden until the next playback frame sizes them: resizing an
        arrow rebuilds its geometry in the browser (~20 ms each in software WebGL), which
        every slider step would pay six times over.
        """
        self._kinematics = dict(kinematics)
        for name, arrows in self.arrows.items():
            if self._arrow_forces.get(name) is not None:
                arrows.visible = False
        self._arrow_forces = {}

    def set_visible(self, names: Iterable[str]) -> None:
        """Show only the vehicles of ``names``."""
        names = tuple(names)
        if names == self._visible:
            return
        for name in set(names) - set(self._visible):
            self._sent.pop(name, None)  # it stood still while hidden: send its pose
        self._visible = names
        for name, frame in self.vehicles.items():
            frame.visible = name in names

    @property
    def duration_s(self) -> float:
        """Longest simulated time of the cases [s] (0 before any result)."""
        return max((k.duration_s for k in self._kinematics.values()), default=0.0)

    def poses(self, time_s: float) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
        """Per visible case: vehicle position [m], the wheels' wxyz (4, 4) and the four
        axle braking forces [N] at ``time_s``."""
        out = {}
        for name in self._visible:
            kin = self._kinematics.get(name)
            if kin is None:
                continue
            x, front, rear = kin.at(time_s)
            out[name] = (x, _wheel_quaternions(np.array([front, front, rear, rear])),
                         kin.forces_at(time_s))
        return out

    def draw(self, time_s: float, atomic, arrows: bool = False) -> None:
        """Move the vehicles and turn the wheels to ``time_s``; with ``arrows``, size the
        force arrows too (the player does it at a few hertz while playing: see
        :meth:`set_results` for why not on every frame or update).

        ``atomic`` is the client's ``atomic()`` context: the poses of one frame reach the
        browser together, so no vehicle is drawn a frame ahead of its wheels.
        """
        poses = self.poses(time_s)
        # Only what moved is sent: an unchanged pose would still make the browser
        # render a frame, which is costly without a GPU (e.g. new results at t = 0).
        changed = {name: pose for name, pose in poses.items()
                   if not _same_pose(self._sent.get(name), pose)}
        resize = {}
        if arrows:
            for name, (_x, _w, forces) in poses.items():
                shown = self._arrow_forces.get(name)
                if shown is None or np.max(np.abs(shown - forces)) > ARROW_STEP_N:
                    resize[name] = forces
        if not changed and not resize:
            return
        with atomic():
            for name, (x, wheel_wxyzs, forces) in changed.items():
                self.vehicles[name].position = (x, self.lane_y_m(name), 0.0)
                self.wheels[name].batched_wxyzs = wheel_wxyzs
                self._sent[name] = (x, wheel_wxyzs, forces)
            for name, forces in resize.items():
                handle = self.arrows[name]
                handle.points = self._arrow_points(forces)
                if self._arrow_forces.get(name) is None:
                    handle.visible = True
                self._arrow_forces[name] = forces
