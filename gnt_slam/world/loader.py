"""World YAML loading and validation: polygon worlds here, map_server worlds in raster.py.

Polygon world keys: ``boundary`` (outer ring), ``obstacles`` (list of rings), optional
``start: [x, y, theta]``, ``name``, ``description``. A ring is a list of ``[x, y]`` points in
metres that is explicitly closed (the last point repeats the first), with at least three
distinct vertices, and simple (not self-intersecting). Obstacles may overlap each other and the
boundary (walls drawn as thin rectangles): free space = boundary minus the union of obstacles.
Every problem raises :class:`WorldError` naming the file and the problem.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import yaml
from shapely.geometry import Polygon
from shapely.ops import polylabel

from gnt_slam.errors import WorldError
from gnt_slam.world.model import World

log = logging.getLogger(__name__)

WORLDS_DIR = Path(__file__).resolve().parents[2] / "worlds"
START_CLEARANCE_M = 0.3  # a start must clear walls by the default robot radius (0.2 m) + margin
MAX_ABS_COORD_M = 1.0e5  # coordinates beyond this are typos, not buildings
COMMON_KEYS = {"name", "description", "start"}
POLYGON_KEYS = COMMON_KEYS | {"boundary", "obstacles"}
GENERATED_PREFIX = "generated:"


def resolve_world_path(name_or_path: str | Path) -> Path:
    """A file path, or the name of a built-in world in the repository's worlds/ folder."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise WorldError("world file not found", path)
        return path
    builtin = WORLDS_DIR / f"{name_or_path}.yaml"
    if builtin.is_file():
        return builtin
    names = ", ".join(sorted(p.stem for p in WORLDS_DIR.glob("*.yaml")))
    raise WorldError(f"unknown world {str(name_or_path)!r} (built-in: {names})")


def load_world(name_or_path: str | Path) -> World:
    """Load a built-in world by name, a world YAML file, or ``generated:K`` (seeded floor plan)."""
    if isinstance(name_or_path, str) and name_or_path.startswith(GENERATED_PREFIX):
        return _generated_world(name_or_path)
    path = resolve_world_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise WorldError(f"not valid YAML ({err.__class__.__name__})", path) from None
    except (OSError, UnicodeDecodeError) as err:
        raise WorldError(f"cannot read file ({err.__class__.__name__})", path) from None
    return world_from_dict(data, path)


def _generated_world(spec: str) -> World:
    """``generated:K`` -> :func:`gnt_slam.world.generator.generate_world` (K), named generated_K."""
    from gnt_slam.world.generator import generate_world

    seed_text = spec[len(GENERATED_PREFIX):]
    if not seed_text.isdigit():
        raise WorldError(f"bad world {spec!r}: expected generated:K with K a seed >= 0")
    return generate_world(int(seed_text))


def world_from_dict(data: Any, path: Path | None = None, name: str | None = None) -> World:
    """Validate a parsed world document into a World (``path`` names the file in errors)."""
    if not isinstance(data, dict):
        raise WorldError("top level must be a mapping of world keys", path)
    bad_keys = [k for k in data if not isinstance(k, str)]
    if bad_keys:
        raise WorldError(f"keys must be strings, got {bad_keys[0]!r}", path)
    if "image" in data:
        from gnt_slam.world.raster import raster_world_from_dict

        return raster_world_from_dict(data, path, name)
    _check_keys(data, POLYGON_KEYS, path)
    if "boundary" not in data:
        raise WorldError("missing 'boundary' (or 'image' for a map_server world)", path)
    boundary = parse_ring(data["boundary"], "boundary", path)
    obstacles_raw = data.get("obstacles") or []
    if not isinstance(obstacles_raw, list):
        raise WorldError("'obstacles' must be a list of rings", path)
    obstacles = [parse_ring(r, f"obstacles[{k}]", path) for k, r in enumerate(obstacles_raw)]
    free = boundary.difference(shapely.union_all(obstacles)) if obstacles else boundary
    free = shapely.make_valid(free) if not free.is_valid else free
    free = shapely.union_all([g for g in shapely.get_parts(free) if g.geom_type == "Polygon"])
    if free.is_empty or free.area <= 0.0:
        raise WorldError("obstacles leave no free space inside the boundary", path)
    return finish_world(data, free, path, name)


def finish_world(data: dict, free, path: Path | None, name: str | None, raster=None) -> World:
    """Common tail: name, description and a validated (or derived) start pose."""
    name = name or _text(data, "name", path) or (path.stem if path else "world")
    description = _text(data, "description", path) or ""
    world = World(name, free, np.zeros(3), description=description, path=path, raster=raster)
    world.start = parse_start(data.get("start"), world, path)
    return world


def parse_start(value: Any, world: World, path: Path | None) -> np.ndarray:
    """[x, y, theta] free with START_CLEARANCE_M; missing -> the most clear free point."""
    if value is None:
        largest = max(shapely.get_parts(world.free_region), key=lambda g: g.area)
        centre = polylabel(largest, tolerance=0.05)
        return np.array([centre.x, centre.y, 0.0])
    start = _numbers(value, 3, "start", path)
    if not world.is_free(start[None, :2], START_CLEARANCE_M)[0]:
        raise WorldError(
            f"start {start[:2].tolist()} is inside a wall, outside the world or closer than "
            f"{START_CLEARANCE_M} m to a wall",
            path,
        )
    start[2] = math.remainder(start[2], 2 * math.pi)
    return start


def parse_ring(value: Any, field: str, path: Path | None) -> Polygon:
    """A closed, simple ring of >= 3 distinct [x, y] points -> shapely Polygon."""
    if not isinstance(value, list) or not all(isinstance(p, list | tuple) for p in value):
        raise WorldError(f"{field}: a ring must be a list of [x, y] points", path)
    pts = np.array([_numbers(p, 2, f"{field} point", path) for p in value]).reshape(-1, 2)
    if len(pts) < 4 or len(np.unique(pts[:-1], axis=0)) < 3:
        raise WorldError(f"{field}: a ring needs at least 3 distinct points (and closure)", path)
    if not np.array_equal(pts[0], pts[-1]):
        raise WorldError(f"{field}: ring is open (the last point must repeat the first)", path)
    polygon = Polygon(pts)
    if not polygon.is_valid or polygon.area <= 0.0:
        reason = shapely.is_valid_reason(polygon) if polygon.area > 0 else "zero area"
        raise WorldError(f"{field}: ring is self-intersecting or degenerate ({reason})", path)
    return polygon


def _numbers(value: Any, n: int, field: str, path: Path | None) -> np.ndarray:
    ok = isinstance(value, list | tuple) and len(value) == n
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    if not ok:
        raise WorldError(f"{field}: expected a list of {n} numbers, got {value!r:.60}", path)
    arr = np.array(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(np.abs(arr) > MAX_ABS_COORD_M):
        raise WorldError(f"{field}: numbers must be finite and within {MAX_ABS_COORD_M:g}", path)
    return arr


def _text(data: dict, key: str, path: Path | None) -> str | None:
    value = data.get(key)
    if value is not None and not isinstance(value, str):
        raise WorldError(f"'{key}' must be a string", path)
    return value


def _check_keys(data: dict, allowed: set[str], path: Path | None) -> None:
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise WorldError(f"unknown key(s) {unknown}; allowed: {sorted(allowed)}", path)
