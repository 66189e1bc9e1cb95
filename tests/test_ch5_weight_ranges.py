"""Chapter-5 supervisor weight ranges (issue 18): R0 reaches below 0.1, where fixed weights first give zero
collisions in arenas b and c (bench/ch5_shield_weight_grid.py); the log mapping covers the whole range."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from chapters.ch5_shield.config import SupervisorSettings, load_config
from chapters.ch5_shield.supervisor import Supervisor


def test_r0_range_reaches_below_the_old_lower_bound() -> None:
    assert load_config().supervisor.r0_range == (0.01, 10.0)
    assert SupervisorSettings().r0_range == (0.01, 10.0)
    assert load_config().supervisor.w_obst_range == (0.001, 1.0)


def test_log_mapping_spans_the_configured_ranges() -> None:
    holder = SimpleNamespace(settings=load_config().supervisor)
    lo_r0, lo_w = Supervisor.weights(holder, np.full(6, -1.0))  # type: ignore[arg-type]
    hi_r0, hi_w = Supervisor.weights(holder, np.full(6, 1.0))  # type: ignore[arg-type]
    mid_r0, _ = Supervisor.weights(holder, np.zeros(6))  # type: ignore[arg-type]
    assert np.allclose(lo_r0, 0.01) and np.allclose(hi_r0, 10.0) and np.allclose(mid_r0, np.sqrt(0.1))
    assert np.allclose(lo_w, 0.001) and np.allclose(hi_w, 1.0)
