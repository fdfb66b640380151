"""The real mit-csail log against its ground-truth relations (Kümmerle et al. 2009, CC-BY):
the relation-error floor of issue 11, and an injected false closure that must not break it."""

from pathlib import Path

import numpy as np
import pytest

from gnt_slam.config import GntSlamConfig
from gnt_slam.eval.log_slam import process_log
from gnt_slam.eval.relations import read_relations, relation_errors

DATA = Path(__file__).resolve().parents[2].parent / "shared/data"
LOG, RELATIONS = DATA / "mit-csail.clf", DATA / "mit-csail.relations"
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not (LOG.exists() and RELATIONS.exists()),
                                 reason=f"real log or relations not found under {DATA}")]
FLOOR_M = 0.10  # better than published scan matching on this log (0.106 m)


def _relation_error(run) -> float:
    err = relation_errors(run["stamps_s"], run["est_poses"], read_relations(RELATIONS))
    return float(np.mean(err.trans_m))


@pytest.fixture(scope="module")
def clean_error():
    return _relation_error(process_log(LOG, GntSlamConfig(), progress=False))


def test_mit_csail_relation_error_floor(clean_error):
    assert clean_error <= FLOOR_M


def test_injected_false_closure_keeps_the_relation_error(clean_error, monkeypatch):
    """A confident closure 2 m / 1 m / 1 rad off, between keyframes 40 apart, injected at
    keyframe 300 (before the first real loop): the back end must drop or discount it."""
    from gnt_slam.slam.slam_mapper import SlamMapper

    original = SlamMapper._after_keyframe

    def with_false_closure(self, kf):
        original(self, kf)
        if kf.index == 300:
            info = np.diag([1 / 0.02**2, 1 / 0.02**2, 1 / 0.01**2])
            self.add_loop_constraint(kf.index - 40, kf.index, np.array([2.0, 1.0, 1.0]), info)
            self.optimise_and_rebuild()

    monkeypatch.setattr(SlamMapper, "_after_keyframe", with_false_closure)
    bad = _relation_error(process_log(LOG, GntSlamConfig(), progress=False))
    assert bad <= 1.5 * clean_error
