"""The chapter-4 endings diagnostic tells a policy that stands from one that drives (issue 18)."""

from __future__ import annotations

import numpy as np

from chapters.ch4_formation.config import load_config
from chapters.ch4_formation.endings import rollout_endings, summarise


class _Constant:
    """A stand-in agent: the same (v, w) for every robot."""

    def __init__(self, v: float, w: float = 0.0) -> None:
        self.v, self.w = v, w

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return np.tile(np.array([self.v, self.w], dtype=np.float32), (obs.shape[0], 1))


def test_a_standing_policy_ends_by_the_stuck_rule_at_its_own_request() -> None:
    rows = rollout_endings(_Constant(0.0, 0.3), load_config(), "empty", False, episodes=2, max_steps=60)
    assert (rows["ending"] == "stuck").all() and (rows["length"] == 30).all()
    assert (rows["rl_speed"] == 0).all() and (rows["speed_cut"] == 0).all()  # no filter: executed = RL
    s = summarise(rows)
    assert s["endings"] == {"stuck": 2} and s["stuck_policy_stands"] == 2 and s["stuck_filter_stops"] == 0


def test_a_driving_policy_is_not_counted_as_standing() -> None:
    rows = rollout_endings(_Constant(0.5, 0.75), load_config(), "empty", False, episodes=2, max_steps=40)
    assert not (rows["ending"] == "stuck").any()  # circling at 0.5 m/s never holds its position
    assert np.allclose(rows["rl_speed"], 0.5) and summarise(rows)["stuck_policy_stands"] == 0
