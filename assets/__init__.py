"""Static files of the dashboard: the vehicle meshes and their geometry.

Regenerate them with ``python assets/make_vehicle.py`` (``--check`` verifies the
committed files are current).
"""

from __future__ import annotations

import json
from pathlib import Path

ASSETS_DIR = Path(__file__).resolve().parent


def asset_path(name: str) -> Path:
    """Path of a shipped asset file, e.g. ``asset_path("wheel.glb")``."""
    path = ASSETS_DIR / name
    if not path.is_file():
        raise FileNotFoundError(f"asset {name!r} is missing from {ASSETS_DIR}")
    return path


def vehicle_geometry() -> dict:
    """The vehicle metadata written by ``make_vehicle.py`` (axle positions, sizes)."""
    return json.loads(asset_path("vehicle.json").read_text(encoding="utf-8"))
