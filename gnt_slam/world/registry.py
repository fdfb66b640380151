"""The built-in world library: every YAML file in the repository's ``worlds/`` folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gnt_slam.world.loader import WORLDS_DIR, load_world


@dataclass(frozen=True)
class WorldInfo:
    name: str
    size_text: str  # "24.0 x 13.6 m"
    description: str
    path: Path


def builtin_world_paths() -> list[Path]:
    return sorted(WORLDS_DIR.glob("*.yaml"))


def builtin_worlds() -> list[WorldInfo]:
    """Name, size and one-line description of every built-in world (each is loaded once)."""
    infos = []
    for path in builtin_world_paths():
        world = load_world(path)
        width_m, height_m = world.size_m
        infos.append(WorldInfo(path.stem, f"{width_m:.1f} x {height_m:.1f} m",
                               world.description, path))
    return infos


def render_worlds(out_dir: str | Path) -> list[Path]:
    """One PNG per built-in world (walls, free area, start pose) in out_dir; returns the paths."""
    from gnt_slam.world.render import save_world_png

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [save_world_png(load_world(p), out_dir / f"{p.stem}.png")
            for p in builtin_world_paths()]
