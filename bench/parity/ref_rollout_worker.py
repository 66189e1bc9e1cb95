"""Reference side of rollout_parity.py; runs in the reference venv (OmniSafe 0.5.0).

    <reference python> bench/parity/ref_rollout_worker.py CFG_JSON OUT_NPZ

Trains OmniSafe's CPPOPID with the ``custom_cfgs`` in `CFG_JSON` (as algo_parity.py maps them) and, at
every epoch's update, saves what its buffer holds before ``get()``: normalised observations, actions,
log-probabilities, rewards, reward values, raw GAE advantages and value targets (``OUT_NPZ``, one array
per epoch and key, e.g. ``obs_0``), plus the KL stop pass of each update.

Standalone on purpose: it imports nothing of this repository.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

KEYS = ("obs", "act", "logp", "reward", "value_r", "adv_r", "target_value_r")


def main(cfg_path: str, out_path: str) -> None:
    warnings.filterwarnings("ignore")
    import py310_compat  # before Safety-Gymnasium: its dataclasses need Python 3.10's rule

    py310_compat.apply()
    import numpy as np
    import omnisafe
    from omnisafe.algorithms.on_policy.base.policy_gradient import PolicyGradient
    from omnisafe.common.logger import Logger

    saved: dict[str, np.ndarray] = {}
    stops: list[float] = []
    original_update = PolicyGradient._update
    original_store = Logger.store

    def update(self: PolicyGradient) -> None:
        epoch = len(stops)
        for key in KEYS:
            saved[f"{key}_{epoch}"] = self._buf.buffers[0].data[key].detach().cpu().numpy().copy()
        original_update(self)

    def store(self: Logger, data: dict | None = None, /, **kwargs: object) -> None:
        merged = {**(data or {}), **kwargs}
        if "Train/StopIter" in merged:
            stops.append(float(merged["Train/StopIter"]))
        original_store(self, data, **kwargs)

    PolicyGradient._update = update  # type: ignore[method-assign]
    Logger.store = store  # type: ignore[method-assign]
    cfgs = json.loads(Path(cfg_path).read_text())
    agent = omnisafe.Agent("CPPOPID", "SafetyHalfCheetahVelocity-v1", custom_cfgs=cfgs)
    agent.learn()
    np.savez(out_path, stop_iter=np.asarray(stops), **saved)


if __name__ == "__main__":
    main(*sys.argv[1:3])
