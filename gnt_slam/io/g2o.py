"""g2o pose graphs (2-D): ``VERTEX_SE2 id x y theta`` and
``EDGE_SE2 i j dx dy dtheta I11 I12 I13 I22 I23 I33`` (upper triangle of the 3x3 information,
order x, y, theta). ``gtsam.readG2o(path, is3D=False)`` reads these files back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gnt_slam.errors import FileFormatError
from gnt_slam.slam.base import GraphEdge, Keyframe

_UPPER = np.triu_indices(3)  # row-major upper triangle: (0,0) (0,1) (0,2) (1,1) (1,2) (2,2)


def g2o_lines(keyframes: list[Keyframe], edges: list[GraphEdge]) -> list[str]:
    lines = [f"VERTEX_SE2 {kf.index} {kf.T_map_robot[0]:.9f} {kf.T_map_robot[1]:.9f} "
             f"{kf.T_map_robot[2]:.9f}" for kf in keyframes]
    for e in edges:
        info = np.asarray(e.information, dtype=float)[_UPPER]
        values = " ".join(f"{v:.9g}" for v in (*e.measurement, *info))
        lines.append(f"EDGE_SE2 {e.i} {e.j} {values}")
    return lines


def write_g2o(path: str | Path, keyframes: list[Keyframe], edges: list[GraphEdge]) -> None:
    Path(path).write_text("\n".join(g2o_lines(keyframes, edges)) + "\n")


def _finite(tokens: list[str]) -> np.ndarray:
    values = np.array(tokens, dtype=float)
    if not np.isfinite(values).all():
        raise ValueError("non-finite value")
    return values


def read_g2o(path: str | Path) -> tuple[dict[int, np.ndarray], list[tuple[int, int, np.ndarray,
                                                                           np.ndarray]]]:
    """Vertices {id: pose} and edges [(i, j, T_i_j, information 3x3)] of a 2-D g2o file."""
    path = Path(path)
    vertices: dict[int, np.ndarray] = {}
    edges = []
    try:
        text = path.read_text()
    except OSError as err:
        raise FileFormatError(f"cannot read g2o file ({err.strerror})", path) from None
    except UnicodeDecodeError:
        raise FileFormatError("not a text file", path) from None
    for lineno, line in enumerate(text.splitlines(), start=1):
        tok = line.split()
        try:
            if tok and tok[0] == "VERTEX_SE2":
                if len(tok) < 5:
                    raise ValueError("VERTEX_SE2 needs an id and x y theta")
                vertices[int(tok[1])] = _finite(tok[2:5])
            elif tok and tok[0] == "EDGE_SE2":
                if len(tok) < 12:
                    raise ValueError("EDGE_SE2 needs i j, x y theta and 6 information entries")
                info = np.zeros((3, 3))
                info[_UPPER] = _finite(tok[6:12])
                info = info + np.triu(info, 1).T
                edges.append((int(tok[1]), int(tok[2]), _finite(tok[3:6]), info))
        except (ValueError, IndexError):
            raise FileFormatError(f"malformed {tok[0]} line (a missing, non-numeric or "
                                  "non-finite field)", path, lineno) from None
    return vertices, edges
