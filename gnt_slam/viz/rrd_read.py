"""Read a gnt_slam rerun recording (``--rrd FILE``) back with the rerun SDK's chunk API
(``rerun.chunk.RrdReader``, rerun >= 0.32; the older ``rerun.dataframe`` is gone in 0.41), for
tests and for the summary figure of ``docs/rrd_summary.py``.

Every (entity path, component) becomes a :class:`Column`: its rows sorted by one timeline, each
row one logged value (a pyarrow list scalar), with helpers that turn the values the recording
uses back into numpy arrays.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gnt_slam.errors import FileFormatError


@dataclass
class Column:
    """The rows of one component of one entity, sorted by ``timeline`` (static: index -1)."""

    index: np.ndarray  # (N,) timeline values, e.g. steps
    values: list  # (N,) pyarrow list scalars

    def last(self):
        return self.values[-1]


@dataclass
class RrdRecording:
    """Columns of a recording keyed by (entity path, component), e.g.
    ``("/map/points", "Points2D:positions")``."""

    path: Path
    timeline: str
    columns: dict[tuple[str, str], Column] = field(default_factory=dict)

    @property
    def entity_paths(self) -> list[str]:
        return sorted({entity for entity, _ in self.columns})

    def column(self, entity: str, component: str) -> Column | None:
        return self.columns.get((entity, component))

    def rows(self, entity: str) -> int:
        """Rows of the entity's most-logged component."""
        counts = [len(c.index) for (e, _), c in self.columns.items() if e == entity]
        return max(counts, default=0)

    def timeline_values(self) -> np.ndarray:
        """Distinct values of the timeline over every column (e.g. the steps logged)."""
        values = [c.index[c.index >= 0] for c in self.columns.values()]
        return np.unique(np.concatenate(values)) if values else np.zeros(0, dtype=int)


def positions_xy(value) -> np.ndarray:
    """(n, 2) of a ``Points2D:positions`` value."""
    if value is None or not value.is_valid:
        return np.zeros((0, 2))
    return np.asarray(value.values.flatten().to_numpy(zero_copy_only=False)).reshape(-1, 2)


def strips_xy(value) -> list[np.ndarray]:
    """The (n_i, 2) polylines of a ``LineStrips2D:strips`` value."""
    if value is None or not value.is_valid:
        return []
    return [np.asarray(s.values.flatten().to_numpy(zero_copy_only=False)).reshape(-1, 2)
            for s in value.values]


def scalar(value) -> float:
    """The first number of a ``Scalars:scalars`` value."""
    return float(value.values[0].as_py())


def read_rrd(path: str | Path, timeline: str = "step") -> RrdRecording:
    """The first recording of an .rrd file, every column sorted by ``timeline`` (``step`` for
    explore runs, ``scan`` for logs); an unreadable file raises FileFormatError."""
    import rerun as rr

    path = Path(path)
    try:
        store = rr.chunk.RrdReader(path).stream().collect()
    except (OSError, ValueError) as err:
        raise FileFormatError(f"cannot read rerun recording ({err})", path) from None
    rows: dict[tuple[str, str], list[tuple[int, object]]] = defaultdict(list)
    for chunk in store.stream():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        index = (batch.column(timeline).cast("int64").to_numpy(zero_copy_only=False)
                 if timeline in names else np.full(batch.num_rows, -1))
        for name in names:
            kind = (batch.schema.field(name).metadata or {}).get(b"rerun:kind")
            if kind != b"data":
                continue
            col = batch.column(name)
            key = (chunk.entity_path, name)
            rows[key] += [(int(index[i]), col[i]) for i in range(batch.num_rows)]
    out = RrdRecording(path, timeline)
    for key, items in rows.items():
        items.sort(key=lambda r: r[0])
        out.columns[key] = Column(np.array([i for i, _ in items]), [v for _, v in items])
    return out
