"""exploration.gif: the mission's snapshots (map, gaps, tree, robot) as an animated GIF."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from PIL import Image  # noqa: E402

from gnt_slam.viz.figures import mission_figure  # noqa: E402

FRAME_MS = 200
FRAME_DPI = 60
MAX_FRAMES = 150


def write_gif(path: Path, mission) -> Path:
    """Render every snapshot (at most MAX_FRAMES, evenly thinned) and write an animated GIF."""
    snaps = mission.recorder.snapshots
    stride = max(1, -(-len(snaps) // MAX_FRAMES))
    chosen = snaps[::stride]
    if snaps and chosen[-1] is not snaps[-1]:
        chosen.append(snaps[-1])
    frames = []
    for snap in chosen:
        fig = mission_figure(mission, snap)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=FRAME_DPI)
        plt.close(fig)
        buf.seek(0)
        frames.append(Image.open(buf).convert("P", palette=Image.Palette.ADAPTIVE))
    if not frames:
        return path
    frames[0].save(
        path, save_all=True, append_images=frames[1:], duration=FRAME_MS, loop=0, optimize=True
    )
    return path
