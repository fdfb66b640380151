"""gnt_slam: Gap Navigation Tree exploration on a pose-graph SLAM map."""

import logging

__version__ = "0.1.0"
logging.getLogger(__name__).addHandler(logging.NullHandler())
