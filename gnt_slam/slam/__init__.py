"""Mapping: scans to keyframes, ICP, pose graph, loop closure and the point map.

``make_mapper(kind, slam_config, max_range_m)`` returns one of the interchangeable mappers.
"""

from __future__ import annotations

from gnt_slam.config import SlamConfig
from gnt_slam.errors import ConfigError
from gnt_slam.slam.base import Mapper
from gnt_slam.slam.mappers import GroundTruthMapper, OdometryMapper
from gnt_slam.slam.slam_mapper import SlamMapper

__all__ = ["GroundTruthMapper", "OdometryMapper", "SlamMapper", "make_mapper"]

_MAPPERS = {"slam": SlamMapper, "odometry": OdometryMapper, "ground-truth": GroundTruthMapper}


def make_mapper(kind: str, slam_config: SlamConfig, max_range_m: float) -> Mapper:
    """``kind`` in {"slam", "odometry", "ground-truth"}."""
    try:
        cls = _MAPPERS[str(kind)]
    except KeyError:
        raise ConfigError(f"unknown mapping {kind!r}; choose one of {sorted(_MAPPERS)}") from None
    return cls(slam_config, max_range_m)
