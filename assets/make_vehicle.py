"""Generate the low-poly vehicle assets of the RECS Explorer.

The script builds a small, flat-shaded passenger car from a handful of
primitives and writes it as plain binary glTF 2.0 files (``.glb``): no Draco
compression, no extensions, no external URIs, every buffer embedded.

Files written
-------------
``vehicle_body.glb``
    The car body without wheels: bevelled lower body with wheel arches, a
    cabin with sloped windshield and rear window, dark window panels,
    bumpers, grille, headlights and tail lights.  The paint is a neutral
    light grey so that the app can tint it.
``wheel.glb``
    One wheel (tyre, rim, five spokes and a hub) centred at the origin with
    its spin axis along +Y.  It is symmetric in Y, so the same file serves
    the left and the right side.
``vehicle.json``
    The geometry metadata the app needs (wheel radius, axle positions,
    track, overall dimensions, wheel positions, file names).

Coordinate frame (the app's world frame is Z-up): X forward (driving
direction), Y to the left, Z up.  The body origin lies on the ground plane
(z = 0) below the centre of gravity, so the front axle is at
x = +1.013 m and the rear axle at x = -0.702 m.  The app places each wheel
at ``wheel_positions`` from ``vehicle.json`` and spins it about its local Y
axis.

Every face has its own vertices (per-face normals), so the meshes stay
flat-shaded even when a viewer recomputes vertex normals.  The output is
deterministic: the same bytes on every run.

Usage
-----
``python assets/make_vehicle.py``
    Write the files into the folder of this script.
``python assets/make_vehicle.py --out DIR``
    Write the files into ``DIR`` instead.
``python assets/make_vehicle.py --check``
    Do not write anything; exit with status 1 if the files in the output
    folder differ from what the script would generate.

Only numpy and the Python standard library are needed.
"""

from __future__ import annotations

import argparse
import itertools
import json
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# --------------------------------------------------------------------------
# Vehicle dimensions (metres).  Front/rear axle positions and wheel radius
# are those of the paper's vehicle; the rest is chosen to look plausible.
# --------------------------------------------------------------------------
WHEEL_RADIUS_M = 0.302
FRONT_AXLE_X_M = 1.013  # l_f, CG to front axle
REAR_AXLE_X_M = -0.702  # -l_r, CG to rear axle
TRACK_M = 1.30
TYRE_WIDTH_M = 0.165

FRONT_END_X_M = 1.453  # front face of the front bumper
REAR_END_X_M = -1.147  # rear face of the rear bumper
BODY_HALF_WIDTH_M = 0.725
ROOF_Z_M = 1.25

SHELL_FRONT_X_M = 1.430  # front face of the painted shell
SHELL_REAR_X_M = -1.125  # rear face of the painted shell
SILL_Z_M = 0.17  # underside of the body
BELT_Z_M = 0.78  # top of the lower body, base of the cabin
ARCH_RADIUS_M = 0.335
EDGE_CHAMFER_M = 0.025

TYRE_SEGMENTS = 24
POSITION_DECIMALS = 5  # round positions to 10 um so libm noise cannot leak

BODY_FILE = "vehicle_body.glb"
WHEEL_FILE = "wheel.glb"
META_FILE = "vehicle.json"
GENERATOR = "RECS Explorer assets/make_vehicle.py"


# --------------------------------------------------------------------------
# Materials and mesh building
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Material:
    """A glTF pbrMetallicRoughness material.

    Parameters
    ----------
    name : str
        Material name.
    base_color_rgba : tuple of float
        Linear RGBA base colour factor, each in [0, 1].
    metallic : float
        Metallic factor in [0, 1].
    roughness : float
        Roughness factor in [0, 1].
    emissive_rgb : tuple of float or None
        Emissive factor, or None for a non-emissive material.
    """

    name: str
    base_color_rgba: tuple[float, float, float, float]
    metallic: float
    roughness: float
    emissive_rgb: tuple[float, float, float] | None = None

    def to_gltf(self) -> dict:
        """Return the glTF JSON object of the material.

        Returns
        -------
        dict
            The ``materials[]`` entry.
        """
        out: dict = {
            "name": self.name,
            "pbrMetallicRoughness": {
                "baseColorFactor": list(self.base_color_rgba),
                "metallicFactor": self.metallic,
                "roughnessFactor": self.roughness,
            },
        }
        if self.emissive_rgb is not None:
            out["emissiveFactor"] = list(self.emissive_rgb)
        return out


PAINT = Material("paint", (0.80, 0.80, 0.80, 1.0), 0.2, 0.45)
WINDOW = Material("window", (0.05, 0.07, 0.10, 1.0), 0.3, 0.15)
TRIM = Material("trim", (0.10, 0.10, 0.11, 1.0), 0.0, 0.8)
HEADLIGHT = Material("headlight", (1.0, 0.95, 0.78, 1.0), 0.0, 0.3, (0.8, 0.75, 0.55))
TAILLIGHT = Material("taillight", (0.85, 0.04, 0.03, 1.0), 0.0, 0.3, (0.45, 0.0, 0.0))
TYRE = Material("tyre", (0.06, 0.06, 0.065, 1.0), 0.0, 0.9)
RIM = Material("rim", (0.80, 0.81, 0.83, 1.0), 0.6, 0.35)
RIM_DARK = Material("rim_dark", (0.22, 0.23, 0.25, 1.0), 0.3, 0.6)


def polygon_normal(points_m: np.ndarray) -> np.ndarray:
    """Return the (unnormalised) Newell normal of a 3-D polygon.

    Parameters
    ----------
    points_m : ndarray, shape (n, 3)
        Polygon vertices in order.

    Returns
    -------
    ndarray, shape (3,)
        Normal whose length is twice the polygon area; it points to the side
        from which the vertices appear counter-clockwise.
    """
    nxt = np.roll(points_m, -1, axis=0)
    return np.cross(points_m, nxt).sum(axis=0)


def fan_triangles(n_vertices: int) -> list[tuple[int, int, int]]:
    """Return a triangle fan for a convex polygon.

    Parameters
    ----------
    n_vertices : int
        Number of polygon vertices.

    Returns
    -------
    list of tuple of int
        Triangles as local vertex indices.
    """
    return [(0, i, i + 1) for i in range(1, n_vertices - 1)]


def triangulate_polygon_2d(points: np.ndarray) -> list[tuple[int, int, int]]:
    """Triangulate a simple counter-clockwise 2-D polygon by ear clipping.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Vertices of a simple polygon in counter-clockwise order.

    Returns
    -------
    list of tuple of int
        Counter-clockwise triangles as vertex indices.

    Raises
    ------
    ValueError
        If no ear can be found (the polygon is not simple or not CCW).
    """

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    remaining = list(range(len(points)))
    triangles = []
    while len(remaining) > 3:
        for k in range(len(remaining)):
            i0 = remaining[k - 1]
            i1 = remaining[k]
            i2 = remaining[(k + 1) % len(remaining)]
            a, b, c = points[i0], points[i1], points[i2]
            if cross(a, b, c) <= 1e-12:
                continue  # reflex or degenerate corner
            blocked = False
            for j in remaining:
                if j in (i0, i1, i2):
                    continue
                p = points[j]
                if (
                    cross(a, b, p) >= -1e-12
                    and cross(b, c, p) >= -1e-12
                    and cross(c, a, p) >= -1e-12
                ):
                    blocked = True
                    break
            if not blocked:
                triangles.append((i0, i1, i2))
                remaining.pop(k)
                break
        else:
            raise ValueError("ear clipping failed: polygon not simple or not CCW")
    triangles.append((remaining[0], remaining[1], remaining[2]))
    return triangles


@dataclass
class MeshBuilder:
    """Accumulate flat-shaded polygons that share one material.

    Parameters
    ----------
    name : str
        Mesh (and node) name.
    material : Material
        Material of every face in the mesh.
    """

    name: str
    material: Material
    positions_m: list[np.ndarray] = field(default_factory=list)
    normals: list[np.ndarray] = field(default_factory=list)
    indices: list[tuple[int, int, int]] = field(default_factory=list)
    n_vertices: int = 0

    def add_polygon(
        self,
        points_m: np.ndarray,
        outward: np.ndarray | None = None,
        triangles: list[tuple[int, int, int]] | None = None,
    ) -> None:
        """Add one planar polygon with its own vertices and face normal.

        Parameters
        ----------
        points_m : array_like, shape (n, 3)
            Polygon vertices in order (either winding).
        outward : array_like, shape (3,), optional
            A direction the face should point to; the winding is flipped if
            the polygon's normal points the other way.
        triangles : list of tuple of int, optional
            Triangulation as local indices (consistent with the vertex
            order).  Defaults to a fan, which needs a convex polygon.
        """
        pts = np.round(np.asarray(points_m, dtype=np.float64), POSITION_DECIMALS)
        if triangles is None:
            keep = np.any(np.abs(pts - np.roll(pts, 1, axis=0)) > 0.0, axis=1)
            pts = pts[keep]
            if len(pts) < 3:
                return
            triangles = fan_triangles(len(pts))
        normal = polygon_normal(pts)
        length = float(np.linalg.norm(normal))
        if length < 1e-10:
            return  # degenerate face
        normal = normal / length
        if outward is not None and float(np.dot(normal, outward)) < 0.0:
            normal = -normal
            triangles = [(a, c, b) for a, b, c in triangles]
        base = self.n_vertices
        self.positions_m.append(pts)
        self.normals.append(np.tile(normal, (len(pts), 1)))
        self.indices.extend((base + a, base + b, base + c) for a, b, c in triangles)
        self.n_vertices += len(pts)

    def add_convex_solid(self, faces_m: list[np.ndarray]) -> None:
        """Add the faces of a convex solid, each oriented away from its centre.

        Parameters
        ----------
        faces_m : list of ndarray, shape (n_i, 3)
            Convex planar faces of the solid.
        """
        corners = np.unique(np.round(np.concatenate(faces_m), 9), axis=0)
        centre = corners.mean(axis=0)
        for face in faces_m:
            self.add_polygon(face, outward=np.mean(face, axis=0) - centre)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the mesh as arrays ready for glTF.

        Returns
        -------
        positions_m : ndarray, shape (n, 3), float32
        normals : ndarray, shape (n, 3), float32
        indices : ndarray, shape (3 m,), uint16 or uint32
        """
        positions = np.concatenate(self.positions_m).astype(np.float32)
        normals = np.concatenate(self.normals).astype(np.float32)
        index_type = np.uint16 if self.n_vertices < 65535 else np.uint32
        indices = np.asarray(self.indices, dtype=index_type).reshape(-1)
        return positions, normals, indices


# --------------------------------------------------------------------------
# Primitive solids (each returns a list of faces)
# --------------------------------------------------------------------------
def box_faces(
    center_m: np.ndarray, half_size_m: np.ndarray, rotation: np.ndarray | None = None
) -> list[np.ndarray]:
    """Return the six faces of an (optionally rotated) box.

    Parameters
    ----------
    center_m : array_like, shape (3,)
        Box centre.
    half_size_m : array_like, shape (3,)
        Half extents along the box's local axes.
    rotation : ndarray, shape (3, 3), optional
        Rotation from the box's local axes to the world.

    Returns
    -------
    list of ndarray, shape (4, 3)
    """
    return chamfered_box_faces(center_m, half_size_m, 0.0, rotation)


def chamfered_box_faces(
    center_m: np.ndarray,
    half_size_m: np.ndarray,
    chamfer_m: float,
    rotation: np.ndarray | None = None,
) -> list[np.ndarray]:
    """Return the faces of a box whose edges and corners are chamfered.

    Parameters
    ----------
    center_m : array_like, shape (3,)
        Box centre.
    half_size_m : array_like, shape (3,)
        Half extents along the box's local axes.
    chamfer_m : float
        Chamfer depth; 0 gives a plain box.
    rotation : ndarray, shape (3, 3), optional
        Rotation from the box's local axes to the world.

    Returns
    -------
    list of ndarray
        6 face polygons, plus 12 edge quads and 8 corner triangles when
        ``chamfer_m > 0``.
    """
    center = np.asarray(center_m, dtype=np.float64)
    half = np.asarray(half_size_m, dtype=np.float64)
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)

    def vertex(axis: int, signs: tuple[int, int, int]) -> np.ndarray:
        """Corner ``signs`` as seen from the face normal to ``axis``."""
        local = np.array(signs, dtype=np.float64) * (half - chamfer_m)
        local[axis] = signs[axis] * half[axis]
        return center + rot @ local

    faces = []
    square = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        for sign in (-1, 1):
            loop = []
            for sa, sb in square:
                signs = [0, 0, 0]
                signs[axis], signs[a], signs[b] = sign, sa, sb
                loop.append(vertex(axis, tuple(signs)))
            faces.append(np.array(loop))
    if chamfer_m <= 0.0:
        return faces
    for i, j in ((0, 1), (0, 2), (1, 2)):
        k = 3 - i - j
        for si in (-1, 1):
            for sj in (-1, 1):
                quad = []
                for axis, sk in ((i, -1), (i, 1), (j, 1), (j, -1)):
                    signs = [0, 0, 0]
                    signs[i], signs[j], signs[k] = si, sj, sk
                    quad.append(vertex(axis, tuple(signs)))
                faces.append(np.array(quad))
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                faces.append(np.array([vertex(axis, (sx, sy, sz)) for axis in range(3)]))
    return faces


def loft_faces(rings_m: list[np.ndarray]) -> list[np.ndarray]:
    """Return the faces of a solid lofted through closed rings.

    Parameters
    ----------
    rings_m : list of ndarray, shape (n, 3)
        Closed rings with matching vertex counts; consecutive rings are
        joined by quads and the first and last rings are capped.

    Returns
    -------
    list of ndarray
    """
    faces = [rings_m[0], rings_m[-1]]
    for lower, upper in itertools.pairwise(rings_m):
        n = len(lower)
        for i in range(n):
            j = (i + 1) % n
            faces.append(np.array([lower[i], lower[j], upper[j], upper[i]]))
    return faces


def revolve(
    builder: MeshBuilder,
    profile_ry_m: np.ndarray,
    n_segments: int,
    angle_offset_rad: float = 0.0,
) -> None:
    """Revolve a closed (r, y) profile about the Y axis.

    The point (r, y) at angle theta maps to (r cos theta, y, r sin theta).

    Parameters
    ----------
    builder : MeshBuilder
        Receives the faces.
    profile_ry_m : array_like, shape (n, 2)
        Closed cross-section (radius, axial position); either winding.
    n_segments : int
        Number of segments around the axis.
    angle_offset_rad : float
        Angle of the first segment boundary.
    """
    profile = np.asarray(profile_ry_m, dtype=np.float64)
    nxt = np.roll(profile, -1, axis=0)
    area2 = float(np.sum(profile[:, 0] * nxt[:, 1] - nxt[:, 0] * profile[:, 1]))
    orient = 1.0 if area2 > 0.0 else -1.0  # +1: CCW in (r, y)
    angles = angle_offset_rad + 2.0 * np.pi * np.arange(n_segments + 1) / n_segments
    cos_a, sin_a = np.cos(angles), np.sin(angles)
    for (r0, y0), (r1, y1) in zip(profile, nxt, strict=True):
        out_r, out_y = orient * (y1 - y0), -orient * (r1 - r0)
        for s in range(n_segments):
            c0, s0, c1, s1 = cos_a[s], sin_a[s], cos_a[s + 1], sin_a[s + 1]
            quad = np.array(
                [
                    [r0 * c0, y0, r0 * s0],
                    [r1 * c0, y1, r1 * s0],
                    [r1 * c1, y1, r1 * s1],
                    [r0 * c1, y0, r0 * s1],
                ]
            )
            mid = 0.5 * (angles[s] + angles[s + 1])
            outward = np.array([out_r * np.cos(mid), out_y, out_r * np.sin(mid)])
            builder.add_polygon(quad, outward=outward)


def offset_polygon_2d(points: np.ndarray, distance: float) -> np.ndarray:
    """Offset a CCW 2-D polygon inwards with mitred corners.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Counter-clockwise polygon.
    distance : float
        Inward offset; must be small compared with the edge lengths.

    Returns
    -------
    ndarray, shape (n, 2)
        The offset polygon; each edge is parallel to the original one.
    """
    prev_pts = np.roll(points, 1, axis=0)
    next_pts = np.roll(points, -1, axis=0)

    def inward_normal(d: np.ndarray) -> np.ndarray:
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        return np.stack([-d[:, 1], d[:, 0]], axis=1)

    n_in = inward_normal(points - prev_pts)
    n_out = inward_normal(next_pts - points)
    scale = distance / (1.0 + np.sum(n_in * n_out, axis=1, keepdims=True))
    return points + (n_in + n_out) * scale


# --------------------------------------------------------------------------
# The vehicle body
# --------------------------------------------------------------------------
def body_side_profile() -> tuple[np.ndarray, list[bool]]:
    """Return the side silhouette (x, z) of the lower body.

    Returns
    -------
    points_xz_m : ndarray, shape (n, 2)
        Counter-clockwise outline (x to the right, z up) with the two wheel
        arches cut out of the bottom edge.
    arch_edges : list of bool
        For each edge ``i -> i + 1``, whether it belongs to a wheel arch.
    """
    x_f, x_r, z_b = SHELL_FRONT_X_M, SHELL_REAR_X_M, SILL_Z_M
    points: list[tuple[float, float]] = [(x_r + 0.03, z_b)]
    arch: list[bool] = [False]
    for axle_x in (REAR_AXLE_X_M, FRONT_AXLE_X_M):
        # Vertical jamb up to axle height, an 8-segment half circle, and down.
        points.append((axle_x - ARCH_RADIUS_M, z_b))
        arch.append(True)
        for angle in np.linspace(np.pi, 0.0, 9):
            x = axle_x + ARCH_RADIUS_M * np.cos(angle)
            z = WHEEL_RADIUS_M + ARCH_RADIUS_M * np.sin(angle)
            points.append((float(x), float(z)))
            arch.append(True)
        points.append((axle_x + ARCH_RADIUS_M, z_b))
        arch.append(False)
    points += [
        (x_f - 0.03, z_b),
        (x_f, z_b + 0.03),
        (x_f, 0.63),  # top of the front face
        (x_f - 0.07, 0.70),  # nose of the bonnet
        (0.66, BELT_Z_M),  # base of the windshield
        (x_r + 0.07, BELT_Z_M),  # rear edge of the roof line
        (x_r, 0.71),
        (x_r, z_b + 0.03),
    ]
    arch += [False] * 8
    return np.array(points), arch


def add_lower_body(paint: MeshBuilder, trim: MeshBuilder) -> None:
    """Add the chamfered, arched lower body (an extruded side profile).

    Parameters
    ----------
    paint : MeshBuilder
        Receives the painted faces.
    trim : MeshBuilder
        Receives the wheel-arch liners.
    """
    profile, arch_edges = body_side_profile()
    inset = offset_polygon_2d(profile, EDGE_CHAMFER_M)
    y_out = BODY_HALF_WIDTH_M
    y_in = BODY_HALF_WIDTH_M - EDGE_CHAMFER_M
    side_triangles = triangulate_polygon_2d(inset)

    def xyz(points_xz: np.ndarray, y: float) -> np.ndarray:
        return np.column_stack([points_xz[:, 0], np.full(len(points_xz), y), points_xz[:, 1]])

    for side in (1.0, -1.0):
        paint.add_polygon(
            xyz(inset, side * y_out),
            outward=np.array([0.0, side, 0.0]),
            triangles=side_triangles,
        )
    n = len(profile)
    for i in range(n):
        j = (i + 1) % n
        dx, dz = profile[j] - profile[i]
        out = np.array([dz, 0.0, -dx])  # outward normal of a CCW edge
        target = trim if arch_edges[i] else paint
        strip = xyz(profile[[i, j, j, i]], y_in)
        strip[2:, 1] = -y_in
        target.add_polygon(strip, outward=out)
        for side in (1.0, -1.0):
            quad = np.array(
                [
                    [profile[i, 0], side * y_in, profile[i, 1]],
                    [profile[j, 0], side * y_in, profile[j, 1]],
                    [inset[j, 0], side * y_out, inset[j, 1]],
                    [inset[i, 0], side * y_out, inset[i, 1]],
                ]
            )
            paint.add_polygon(quad, outward=out + np.array([0.0, side, 0.0]))


def cabin_rings() -> list[np.ndarray]:
    """Return the three rectangular rings of the cabin (greenhouse).

    Returns
    -------
    list of ndarray, shape (4, 3)
        Base (on the belt line), shoulder and roof rings; each ring is
        ordered front-left, front-right, rear-right, rear-left.
    """
    #        x_front, x_rear, half_width, z
    specs = [
        (0.64, -1.04, 0.640, BELT_Z_M),
        (0.12, -0.90, 0.575, ROOF_Z_M - 0.04),
        (0.07, -0.86, 0.535, ROOF_Z_M),
    ]
    return [
        np.array([[xf, hw, z], [xf, -hw, z], [xr, -hw, z], [xr, hw, z]], dtype=np.float64)
        for xf, xr, hw, z in specs
    ]


def window_panel(
    corners_m: np.ndarray,
    u_range: tuple[float, float],
    v_range: tuple[float, float],
    cabin_centre_m: np.ndarray,
) -> list[np.ndarray]:
    """Return a thin glass slab lying on one face of the cabin.

    Parameters
    ----------
    corners_m : ndarray, shape (4, 3)
        Cabin face as lower-a, lower-b, upper-b, upper-a corners.
    u_range, v_range : tuple of float
        Window extent in bilinear face coordinates (u along the lower edge,
        v from the lower to the upper edge), each in [0, 1].
    cabin_centre_m : ndarray, shape (3,)
        A point inside the cabin (to orient the slab outwards).

    Returns
    -------
    list of ndarray
        Faces of the slab.
    """
    a0, a1, b1, b0 = corners_m

    def point(u: float, v: float) -> np.ndarray:
        low = (1.0 - u) * a0 + u * a1
        high = (1.0 - u) * b0 + u * b1
        return (1.0 - v) * low + v * high

    (u0, u1), (v0, v1) = u_range, v_range
    quad = np.array([point(u0, v0), point(u1, v0), point(u1, v1), point(u0, v1)])
    normal = polygon_normal(quad)
    normal /= np.linalg.norm(normal)
    if np.dot(normal, quad.mean(axis=0) - cabin_centre_m) < 0.0:
        normal = -normal
    inner = quad + 0.001 * normal
    outer = quad + 0.008 * normal
    return loft_faces([inner, outer])


def build_body() -> list[MeshBuilder]:
    """Build the car body (no wheels).

    Returns
    -------
    list of MeshBuilder
        One mesh per material: paint, windows, trim, headlights, tail lights.
    """
    paint = MeshBuilder("body_paint", PAINT)
    windows = MeshBuilder("body_windows", WINDOW)
    trim = MeshBuilder("body_trim", TRIM)
    headlights = MeshBuilder("body_headlights", HEADLIGHT)
    taillights = MeshBuilder("body_taillights", TAILLIGHT)

    add_lower_body(paint, trim)

    rings = cabin_rings()
    paint.add_convex_solid(loft_faces(rings))
    base, shoulder = rings[0], rings[1]
    centre = np.mean(np.concatenate(rings), axis=0)
    # Faces between base and shoulder rings: (lower-a, lower-b, upper-b, upper-a).
    windshield = np.array([base[0], base[1], shoulder[1], shoulder[0]])
    rear_window = np.array([base[3], base[2], shoulder[2], shoulder[3]])
    left_side = np.array([base[0], base[3], shoulder[3], shoulder[0]])
    right_side = np.array([base[1], base[2], shoulder[2], shoulder[1]])
    windows.add_convex_solid(window_panel(windshield, (0.06, 0.94), (0.08, 0.93), centre))
    windows.add_convex_solid(window_panel(rear_window, (0.08, 0.92), (0.12, 0.90), centre))
    for side in (left_side, right_side):
        windows.add_convex_solid(window_panel(side, (0.05, 0.47), (0.10, 0.90), centre))
        windows.add_convex_solid(window_panel(side, (0.53, 0.93), (0.10, 0.90), centre))

    x_f, x_r = SHELL_FRONT_X_M, SHELL_REAR_X_M
    # Bumpers reach the overall length.
    front_len = FRONT_END_X_M - (x_f - 0.06)
    rear_len = (x_r + 0.06) - REAR_END_X_M
    trim.add_convex_solid(
        chamfered_box_faces(
            [FRONT_END_X_M - 0.5 * front_len, 0.0, 0.275], [0.5 * front_len, 0.70, 0.085], 0.02
        )
    )
    trim.add_convex_solid(
        chamfered_box_faces(
            [REAR_END_X_M + 0.5 * rear_len, 0.0, 0.285], [0.5 * rear_len, 0.70, 0.085], 0.02
        )
    )
    # Inner walls of the wheel wells, so the arches do not form a see-through
    # tunnel between the left and right wheel.
    well_half_y = 0.5 * (TRACK_M - TYRE_WIDTH_M) - 0.03
    well_top_z = WHEEL_RADIUS_M + ARCH_RADIUS_M
    for axle_x in (REAR_AXLE_X_M, FRONT_AXLE_X_M):
        trim.add_convex_solid(
            box_faces(
                [axle_x, 0.0, 0.5 * (SILL_Z_M + well_top_z)],
                [ARCH_RADIUS_M, well_half_y, 0.5 * (well_top_z - SILL_Z_M)],
            )
        )
    # Grille between the headlights, licence-plate recess at the back.
    trim.add_convex_solid(box_faces([x_f + 0.004, 0.0, 0.50], [0.006, 0.28, 0.06]))
    trim.add_convex_solid(box_faces([x_r - 0.004, 0.0, 0.48], [0.006, 0.17, 0.06]))
    # Door handles.
    for side in (1.0, -1.0):
        trim.add_convex_solid(
            box_faces([-0.12, side * (BODY_HALF_WIDTH_M + 0.002), 0.70], [0.05, 0.004, 0.012])
        )
    for side in (1.0, -1.0):
        headlights.add_convex_solid(
            chamfered_box_faces([x_f + 0.006, side * 0.50, 0.555], [0.012, 0.13, 0.045], 0.008)
        )
        taillights.add_convex_solid(
            chamfered_box_faces([x_r - 0.006, side * 0.55, 0.61], [0.012, 0.10, 0.05], 0.008)
        )
    return [paint, windows, trim, headlights, taillights]


# --------------------------------------------------------------------------
# The wheel
# --------------------------------------------------------------------------
def build_wheel() -> list[MeshBuilder]:
    """Build one wheel centred at the origin, spinning about +Y.

    Returns
    -------
    list of MeshBuilder
        Tyre, light rim parts (lip, spokes, hub) and the dark rim disc.
    """
    tyre = MeshBuilder("wheel_tyre", TYRE)
    rim = MeshBuilder("wheel_rim", RIM)
    disc = MeshBuilder("wheel_disc", RIM_DARK)
    r, hw = WHEEL_RADIUS_M, 0.5 * TYRE_WIDTH_M

    tyre_profile = [
        (0.205, -0.06),
        (0.225, -hw),
        (r - 0.017, -hw),
        (r, -hw + 0.028),
        (r, hw - 0.028),
        (r - 0.017, hw),
        (0.225, hw),
        (0.205, 0.06),
    ]
    revolve(tyre, tyre_profile, TYRE_SEGMENTS)
    lip_profile = [(0.17, -0.058), (0.208, -0.058), (0.208, 0.058), (0.17, 0.058)]
    revolve(rim, lip_profile, TYRE_SEGMENTS)
    revolve(disc, [(0.0, -0.045), (0.172, -0.045), (0.172, 0.045), (0.0, 0.045)], TYRE_SEGMENTS)
    revolve(rim, [(0.0, -0.066), (0.055, -0.066), (0.055, 0.066), (0.0, 0.066)], 10)

    n_spokes = 5
    for k in range(n_spokes):
        angle = 0.5 * np.pi + 2.0 * np.pi * k / n_spokes  # first spoke points up
        radial = np.array([np.cos(angle), 0.0, np.sin(angle)])
        tangent = np.array([-np.sin(angle), 0.0, np.cos(angle)])
        rotation = np.column_stack([radial, [0.0, 1.0, 0.0], tangent])
        rim.add_convex_solid(box_faces(0.11 * radial, [0.07, 0.056, 0.022], rotation))
    return [tyre, rim, disc]


# --------------------------------------------------------------------------
# GLB writer
# --------------------------------------------------------------------------
def build_glb(meshes: list[MeshBuilder], scene_name: str) -> bytes:
    """Serialise meshes into a plain binary glTF 2.0 file.

    Parameters
    ----------
    meshes : list of MeshBuilder
        Meshes to write; each becomes one glTF mesh with one primitive and
        one node of the single scene.  Empty meshes are skipped.
    scene_name : str
        Name of the scene.

    Returns
    -------
    bytes
        The GLB file: header, JSON chunk (space padded), BIN chunk (zero
        padded), no extensions and no external URIs.
    """
    blob = bytearray()
    buffer_views: list[dict] = []
    accessors: list[dict] = []
    materials: list[Material] = []
    gltf_meshes: list[dict] = []
    nodes: list[dict] = []

    def add_view(data: bytes, target: int) -> int:
        blob.extend(b"\x00" * (-len(blob) % 4))
        buffer_views.append(
            {"buffer": 0, "byteOffset": len(blob), "byteLength": len(data), "target": target}
        )
        blob.extend(data)
        return len(buffer_views) - 1

    for mesh in meshes:
        if not mesh.indices:
            continue
        positions, normals, indices = mesh.arrays()
        pos_acc = len(accessors)
        accessors.append(
            {
                "bufferView": add_view(positions.tobytes(), 34962),
                "componentType": 5126,
                "count": len(positions),
                "type": "VEC3",
                "min": [float(v) for v in positions.min(axis=0)],
                "max": [float(v) for v in positions.max(axis=0)],
            }
        )
        accessors.append(
            {
                "bufferView": add_view(normals.tobytes(), 34962),
                "componentType": 5126,
                "count": len(normals),
                "type": "VEC3",
            }
        )
        accessors.append(
            {
                "bufferView": add_view(indices.tobytes(), 34963),
                "componentType": 5123 if indices.dtype == np.uint16 else 5125,
                "count": len(indices),
                "type": "SCALAR",
            }
        )
        if mesh.material not in materials:
            materials.append(mesh.material)
        gltf_meshes.append(
            {
                "name": mesh.name,
                "primitives": [
                    {
                        "attributes": {"POSITION": pos_acc, "NORMAL": pos_acc + 1},
                        "indices": pos_acc + 2,
                        "material": materials.index(mesh.material),
                        "mode": 4,
                    }
                ],
            }
        )
        nodes.append({"name": mesh.name, "mesh": len(gltf_meshes) - 1})
    blob.extend(b"\x00" * (-len(blob) % 4))

    gltf = {
        "asset": {"version": "2.0", "generator": GENERATOR},
        "scene": 0,
        "scenes": [{"name": scene_name, "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": gltf_meshes,
        "materials": [m.to_gltf() for m in materials],
        "accessors": accessors,
        "bufferViews": buffer_views,
        "buffers": [{"byteLength": len(blob)}],
    }
    json_bytes = json.dumps(gltf, separators=(",", ":")).encode("utf-8")
    json_bytes += b" " * (-len(json_bytes) % 4)
    total_len = 12 + 8 + len(json_bytes) + 8 + len(blob)
    return b"".join(
        [
            struct.pack("<4sII", b"glTF", 2, total_len),
            struct.pack("<I4s", len(json_bytes), b"JSON"),
            json_bytes,
            struct.pack("<I4s", len(blob), b"BIN\x00"),
            bytes(blob),
        ]
    )


# --------------------------------------------------------------------------
# Metadata and entry point
# --------------------------------------------------------------------------
def vehicle_metadata(body: list[MeshBuilder]) -> dict:
    """Return the geometry metadata written to ``vehicle.json``.

    Parameters
    ----------
    body : list of MeshBuilder
        The body meshes; their bounding box gives the overall dimensions.

    Returns
    -------
    dict
        JSON-serialisable metadata.
    """
    points = np.concatenate([np.concatenate(m.positions_m) for m in body if m.indices])
    lo, hi = points.min(axis=0), points.max(axis=0)
    half_track = 0.5 * TRACK_M
    z = WHEEL_RADIUS_M

    def rounded(values: list[float]) -> list[float]:
        return [round(float(v), 4) + 0.0 for v in values]

    return {
        "description": "Low-poly RECS Explorer vehicle generated by assets/make_vehicle.py",
        "frame": "X forward, Y left, Z up; origin on the ground below the centre of gravity",
        "wheel_radius_m": WHEEL_RADIUS_M,
        "tyre_width_m": TYRE_WIDTH_M,
        "front_axle_x_m": FRONT_AXLE_X_M,
        "rear_axle_x_m": REAR_AXLE_X_M,
        "wheelbase_m": round(FRONT_AXLE_X_M - REAR_AXLE_X_M, 4),
        "track_m": TRACK_M,
        "length_m": round(float(hi[0] - lo[0]), 3),
        "width_m": round(float(hi[1] - lo[1]), 3),
        "height_m": round(float(hi[2]), 3),
        "body_min_m": rounded(lo),
        "body_max_m": rounded(hi),
        "wheel_spin_axis": [0.0, 1.0, 0.0],
        "wheel_positions": {
            "front_left": rounded([FRONT_AXLE_X_M, half_track, z]),
            "front_right": rounded([FRONT_AXLE_X_M, -half_track, z]),
            "rear_left": rounded([REAR_AXLE_X_M, half_track, z]),
            "rear_right": rounded([REAR_AXLE_X_M, -half_track, z]),
        },
        "files": {"body": BODY_FILE, "wheel": WHEEL_FILE},
    }


def generate() -> dict[str, bytes]:
    """Generate all asset files in memory.

    Returns
    -------
    dict of str to bytes
        File name to file content.
    """
    body = build_body()
    wheel = build_wheel()
    meta = json.dumps(vehicle_metadata(body), indent=2) + "\n"
    return {
        BODY_FILE: build_glb(body, "vehicle_body"),
        WHEEL_FILE: build_glb(wheel, "wheel"),
        META_FILE: meta.encode("utf-8"),
    }


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (defaults to ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 1 if ``--check`` found stale files.
    """
    parser = argparse.ArgumentParser(description="Generate the low-poly vehicle GLB assets.")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).resolve().parent,
        help="output folder (default: the folder of this script)",
    )
    parser.add_argument(
        "--check",
        action="store_true",
        help="verify the files in the output folder are up to date instead of writing",
    )
    args = parser.parse_args(argv)
    files = generate()
    if args.check:
        stale = [
            name
            for name, data in files.items()
            if not (args.out / name).is_file() or (args.out / name).read_bytes() != data
        ]
        if stale:
            print(
                f"out of date in {args.out}: {', '.join(stale)}; "
                "run `python assets/make_vehicle.py` to regenerate",
                file=sys.stderr,
            )
            return 1
        print(f"vehicle assets in {args.out} are up to date")
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (args.out / name).write_bytes(data)
        print(f"wrote {args.out / name} ({len(data)} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
