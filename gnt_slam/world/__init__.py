"""Ground-truth worlds: polygon and raster (map_server) loaders, built-in library, generator.

Only sim/, eval/ and the mission wiring may import this package (robot-side code never does).
"""

from gnt_slam.world.loader import WORLDS_DIR, load_world, world_from_dict
from gnt_slam.world.model import World

__all__ = ["WORLDS_DIR", "World", "load_world", "world_from_dict"]
