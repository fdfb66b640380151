"""The Gap Navigation Tree, its journal and repair, and the occluded wedge of a gap."""

from gnt_slam.gnt.journal import JournalEntry
from gnt_slam.gnt.operations import ROOT
from gnt_slam.gnt.tree import GapNavigationTree, TreeError
from gnt_slam.gnt.wedge import occluded_wedge_points

__all__ = ["ROOT", "GapNavigationTree", "JournalEntry", "TreeError", "occluded_wedge_points"]
