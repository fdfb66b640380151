"""Run the SLAM over a real log in a process of its own, pinned to one core before GTSAM and
open3d load (gnt_slam/determinism.py), so that the result is repeatable bit for bit; prints
the relations summary as JSON. ``--inject K`` adds, after keyframe K, a confident false loop
closure 2 m / 1 m / 1 rad off between keyframes K - 40 and K, then re-optimises.

    python tests/slam/real_log_runner.py LOG RELATIONS [--inject K]
"""

from gnt_slam.determinism import pin_to_one_core

pin_to_one_core()

import argparse  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from gnt_slam.config import GntSlamConfig  # noqa: E402
from gnt_slam.eval.log_slam import process_log  # noqa: E402
from gnt_slam.eval.relations import read_relations, relation_errors  # noqa: E402
from gnt_slam.slam.slam_mapper import SlamMapper  # noqa: E402


class _FalseClosureMapper(SlamMapper):
    inject_at = -1

    def _after_keyframe(self, kf):
        super()._after_keyframe(kf)
        if kf.index == self.inject_at:
            info = np.diag([1 / 0.02**2, 1 / 0.02**2, 1 / 0.01**2])
            self.add_loop_constraint(kf.index - 40, kf.index, np.array([2.0, 1.0, 1.0]), info)
            self.optimise_and_rebuild()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("log", type=Path)
    parser.add_argument("relations", type=Path)
    parser.add_argument("--inject", type=int, default=-1)
    args = parser.parse_args()
    if args.inject >= 0:
        import gnt_slam.eval.log_slam as log_slam

        _FalseClosureMapper.inject_at = args.inject
        log_slam.SlamMapper = _FalseClosureMapper
    run = process_log(args.log, GntSlamConfig(), progress=False)
    err = relation_errors(run["stamps_s"], run["est_poses"], read_relations(args.relations))
    print(json.dumps(err.summary()))


if __name__ == "__main__":
    main()
