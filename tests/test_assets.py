"""Tests of the generated vehicle assets in ``assets/``.

The GLB files are read with a tiny parser written here (no trimesh), so the
tests also document what a plain glTF 2.0 binary file must look like for the
viser client: no extensions (no Draco), no external URIs, one embedded
buffer.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ASSETS_DIR = Path(__file__).resolve().parents[1] / "assets"
SCRIPT = ASSETS_DIR / "make_vehicle.py"
META = json.loads((ASSETS_DIR / "vehicle.json").read_text())
GLB_FILES = [META["files"]["body"], META["files"]["wheel"]]

COMPONENT_DTYPES = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
MAX_FILE_BYTES = 200_000


@dataclass
class Glb:
    """A parsed GLB file.

    Attributes
    ----------
    gltf : dict
        The JSON chunk.
    blob : bytes
        The BIN chunk.
    """

    gltf: dict
    blob: bytes

    def accessor(self, index: int) -> np.ndarray:
        """Return the data of one accessor as an array.

        Parameters
        ----------
        index : int
            Accessor index.

        Returns
        -------
        ndarray, shape (count,) or (count, n_components)
        """
        acc = self.gltf["accessors"][index]
        view = self.gltf["bufferViews"][acc["bufferView"]]
        dtype = np.dtype(COMPONENT_DTYPES[acc["componentType"]])
        n_comp = TYPE_SIZES[acc["type"]]
        offset = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        n_bytes = acc["count"] * n_comp * dtype.itemsize
        assert view.get("byteStride", n_comp * dtype.itemsize) == n_comp * dtype.itemsize
        assert acc.get("byteOffset", 0) + n_bytes <= view["byteLength"]
        assert offset % dtype.itemsize == 0
        data = np.frombuffer(self.blob, dtype=dtype, count=acc["count"] * n_comp, offset=offset)
        return data if n_comp == 1 else data.reshape(acc["count"], n_comp)

    def primitives(self) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
        """Return every triangle primitive of the default scene.

        Returns
        -------
        list of tuple
            ``(mesh name, positions (n, 3), normals (n, 3), triangles (m, 3))``.
        """
        out = []
        scene = self.gltf["scenes"][self.gltf.get("scene", 0)]
        for node_index in scene["nodes"]:
            node = self.gltf["nodes"][node_index]
            assert "matrix" not in node and "translation" not in node
            mesh = self.gltf["meshes"][node["mesh"]]
            for prim in mesh["primitives"]:
                assert prim.get("mode", 4) == 4
                positions = self.accessor(prim["attributes"]["POSITION"])
                normals = self.accessor(prim["attributes"]["NORMAL"])
                triangles = self.accessor(prim["indices"]).reshape(-1, 3)
                out.append((mesh["name"], positions, normals, triangles))
        return out

    def all_positions(self) -> np.ndarray:
        """Return the positions of all primitives stacked.

        Returns
        -------
        ndarray, shape (n, 3)
        """
        return np.concatenate([p for _, p, _, _ in self.primitives()])


def parse_glb(data: bytes) -> Glb:
    """Parse and structurally validate a GLB file.

    Parameters
    ----------
    data : bytes
        File content.

    Returns
    -------
    Glb
        The JSON and BIN chunks.
    """
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF"
    assert version == 2
    assert length == len(data)
    json_len, json_type = struct.unpack_from("<I4s", data, 12)
    assert json_type == b"JSON"
    assert json_len % 4 == 0
    json_bytes = data[20 : 20 + json_len]
    gltf = json.loads(json_bytes.decode("utf-8"))
    bin_start = 20 + json_len
    bin_len, bin_type = struct.unpack_from("<I4s", data, bin_start)
    assert bin_type == b"BIN\x00"
    assert bin_len % 4 == 0
    assert bin_start + 8 + bin_len == len(data), "unexpected trailing chunks"
    return Glb(gltf, data[bin_start + 8 : bin_start + 8 + bin_len])


@pytest.fixture(scope="module", params=GLB_FILES)
def glb_path(request: pytest.FixtureRequest) -> Path:
    return ASSETS_DIR / request.param


@pytest.fixture(scope="module")
def body() -> Glb:
    return parse_glb((ASSETS_DIR / META["files"]["body"]).read_bytes())


@pytest.fixture(scope="module")
def wheel() -> Glb:
    return parse_glb((ASSETS_DIR / META["files"]["wheel"]).read_bytes())


def test_glb_is_plain_gltf2(glb_path: Path) -> None:
    data = glb_path.read_bytes()
    assert len(data) < MAX_FILE_BYTES
    glb = parse_glb(data)
    gltf = glb.gltf
    assert gltf["asset"]["version"] == "2.0"
    assert "extensionsUsed" not in gltf
    assert "extensionsRequired" not in gltf
    assert b"KHR_draco_mesh_compression" not in data
    assert b'"extensions"' not in data
    assert len(gltf["buffers"]) == 1
    assert all("uri" not in buf for buf in gltf["buffers"])
    assert all("uri" not in img for img in gltf.get("images", []))
    assert gltf["buffers"][0]["byteLength"] <= len(glb.blob)
    assert len(gltf["scenes"]) == 1
    for view in gltf["bufferViews"]:
        assert view["buffer"] == 0
        assert view.get("byteOffset", 0) + view["byteLength"] <= gltf["buffers"][0]["byteLength"]
    for material in gltf["materials"]:
        assert len(material["pbrMetallicRoughness"]["baseColorFactor"]) == 4


def test_glb_geometry_is_consistent(glb_path: Path) -> None:
    glb = parse_glb(glb_path.read_bytes())
    prims = glb.primitives()
    assert prims
    for name, positions, normals, triangles in prims:
        assert positions.dtype == np.float32 and normals.dtype == np.float32
        assert len(normals) == len(positions)
        assert triangles.size > 0
        assert triangles.min() >= 0 and triangles.max() < len(positions), name
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
    for mesh in glb.gltf["meshes"]:
        for prim in mesh["primitives"]:
            index = prim["attributes"]["POSITION"]
            acc = glb.gltf["accessors"][index]
            positions = glb.accessor(index)
            # POSITION min/max are required by the spec and must be exact.
            np.testing.assert_array_equal(acc["min"], positions.min(axis=0))
            np.testing.assert_array_equal(acc["max"], positions.max(axis=0))


def test_glb_is_flat_shaded_and_outward_wound(glb_path: Path) -> None:
    """Stored normals equal the winding normals; every mesh encloses a positive volume.

    viser recomputes vertex normals from the winding, so the winding must be
    outward and no vertex may be shared between faces of different normals.
    """
    glb = parse_glb(glb_path.read_bytes())
    for name, positions, normals, triangles in glb.primitives():
        p = positions.astype(np.float64)[triangles]
        face_normals = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        lengths = np.linalg.norm(face_normals, axis=1)
        assert np.all(lengths > 0.0), f"{name}: degenerate triangle"
        face_normals /= lengths[:, None]
        for corner in range(3):
            cos = np.sum(face_normals * normals[triangles[:, corner]], axis=1)
            assert np.all(cos > 0.99), f"{name}: winding disagrees with the normals"
        volume_m3 = np.sum(p[:, 0] * np.cross(p[:, 1], p[:, 2])) / 6.0
        assert volume_m3 > 0.0, f"{name}: faces point inwards"


def test_body_matches_metadata(body: Glb) -> None:
    positions = body.all_positions()
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    tol_m = 0.05
    assert hi[0] - lo[0] == pytest.approx(META["length_m"], abs=tol_m)
    assert hi[1] - lo[1] == pytest.approx(META["width_m"], abs=tol_m)
    assert hi[2] == pytest.approx(META["height_m"], abs=tol_m)  # origin on the ground
    assert META["length_m"] == pytest.approx(2.6, abs=0.1)
    assert META["width_m"] == pytest.approx(1.45, abs=0.05)
    assert META["height_m"] == pytest.approx(1.25, abs=0.05)
    assert lo[2] > 0.0, "the body must clear the ground"
    assert abs(lo[1] + hi[1]) < 1e-3, "the body must be symmetric about y = 0"
    assert lo[0] < META["rear_axle_x_m"] < 0.0 < META["front_axle_x_m"] < hi[0]
    names = {m["name"] for m in body.gltf["meshes"]}
    assert {"body_paint", "body_windows", "body_headlights", "body_taillights"} <= names


def test_metadata_values() -> None:
    assert META["wheel_radius_m"] == 0.302
    assert META["front_axle_x_m"] == 1.013
    assert META["rear_axle_x_m"] == -0.702
    assert META["front_axle_x_m"] - META["rear_axle_x_m"] == pytest.approx(1.715)
    assert META["track_m"] == pytest.approx(1.3, abs=0.05)
    half_track = 0.5 * META["track_m"]
    r = META["wheel_radius_m"]
    expected = {
        "front_left": [META["front_axle_x_m"], half_track, r],
        "front_right": [META["front_axle_x_m"], -half_track, r],
        "rear_left": [META["rear_axle_x_m"], half_track, r],
        "rear_right": [META["rear_axle_x_m"], -half_track, r],
    }
    assert set(META["wheel_positions"]) == set(expected)
    for key, xyz in expected.items():
        np.testing.assert_allclose(META["wheel_positions"][key], xyz, atol=1e-9)
    assert META["files"] == {"body": "vehicle_body.glb", "wheel": "wheel.glb"}


def test_wheel_shape(wheel: Glb) -> None:
    positions = wheel.all_positions().astype(np.float64)
    r = META["wheel_radius_m"]
    radius_m = np.max(np.hypot(positions[:, 0], positions[:, 2]))
    assert radius_m == pytest.approx(r, abs=0.01)
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    extent = hi - lo
    np.testing.assert_allclose(0.5 * (lo + hi), 0.0, atol=1e-3)  # centred at the origin
    assert extent[1] < extent[0] and extent[1] < extent[2], "spin axis must be Y"
    assert extent[0] == pytest.approx(2 * r, abs=0.02)
    assert extent[2] == pytest.approx(2 * r, abs=0.02)


def test_wheel_rotation_is_visible(wheel: Glb) -> None:
    """Between hub and rim the light rim parts only cover a few sectors (spokes)."""
    rim = [(p, t) for n, p, _, t in wheel.primitives() if n == "wheel_rim"]
    assert rim
    positions, triangles = rim[0]
    centroids = positions.astype(np.float64)[triangles].mean(axis=1)
    radius_m = np.hypot(centroids[:, 0], centroids[:, 2])
    mid = centroids[(radius_m > 0.08) & (radius_m < 0.15)]
    angles = np.arctan2(mid[:, 2], mid[:, 0])
    counts, _ = np.histogram(angles, bins=36, range=(-np.pi, np.pi))
    assert 0 < np.count_nonzero(counts) <= 0.75 * counts.size


def test_script_reproduces_committed_files(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    for name in [*GLB_FILES, "vehicle.json"]:
        assert (tmp_path / name).read_bytes() == (ASSETS_DIR / name).read_bytes(), (
            f"{name} is stale: run `python assets/make_vehicle.py`"
        )


def test_check_flag(tmp_path: Path) -> None:
    ok = subprocess.run(
        [sys.executable, str(SCRIPT), "--check"], capture_output=True, text=True, check=False
    )
    assert ok.returncode == 0, ok.stderr
    subprocess.run([sys.executable, str(SCRIPT), "--out", str(tmp_path)], check=True)
    (tmp_path / "wheel.glb").write_bytes(b"stale")
    stale = subprocess.run(
        [sys.executable, str(SCRIPT), "--check", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert stale.returncode == 1
    assert "wheel.glb" in stale.stderr
