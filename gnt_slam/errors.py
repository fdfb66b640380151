"""The one error boundary of gnt_slam.

Everything the user can get wrong (a world file, a config, a log) raises a subclass of
:class:`GntSlamError` whose message names the file and the problem, on one line. The CLI catches
``GntSlamError`` in one place, prints the message on one line and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path


def one_line(text: str) -> str:
    """Control characters (line breaks of any kind: \\n, \\r, NEL, ...) escaped, so that a
    message naming a file with a strange name is still one line."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)


class GntSlamError(Exception):
    """Base class of every error gnt_slam raises on bad input; its message is one line."""

    def __init__(self, message: str, path: str | Path | None = None, line: int | None = None):
        self.path = Path(path) if path is not None else None
        self.line = line
        where = ""
        if self.path is not None:
            where = f"{self.path}"
            if line is not None:
                where += f":{line}"
            where += ": "
        super().__init__(one_line(f"{where}{message}"))


class WorldError(GntSlamError):
    """A world file (polygon YAML or map_server YAML + image) is malformed."""


class ConfigError(GntSlamError):
    """A configuration file or value is invalid."""


class LogFormatError(GntSlamError):
    """A laser log (CARMEN) line is malformed."""


class FileFormatError(GntSlamError):
    """A data file (TUM, g2o, PLY, map_server) is malformed or cannot be read or written."""


class RunFolderError(GntSlamError):
    """A run folder cannot be written or read."""


class BagError(GntSlamError):
    """A ROS bag cannot be opened or read, or holds no usable scans or odometry."""


class BagTopicError(BagError):
    """A topic named for a ROS bag is not in it (the message lists the bag's topics)."""
