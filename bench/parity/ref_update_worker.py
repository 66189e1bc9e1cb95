"""Reference side of update_parity.py; runs in the reference venv (OmniSafe 0.5.0).

    <reference python> bench/parity/ref_update_worker.py ROLLOUT_NPZ OUT_JSON

Loads our initial weights into OmniSafe's ``ConstraintActorCritic`` (CPPOPID's yaml model config) and
the rollout into OmniSafe's ``OnPolicyBuffer``, then runs OmniSafe's own ``CPPOPID._update`` (PID step,
advantage standardisation, 64-sample minibatches, critic / cost critic / actor steps) with the KL early
stop off, once per minibatch order, recording KL(pi_old || pi) after every pass (OmniSafe computes it
and hands it to ``distributed.dist_avg``).  Writes ``{"rows": [...]}`` in update_parity.py's columns.

Standalone on purpose: it imports nothing of this repository.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path


class _Logger:
    """The few logger calls `_update` makes; the PID step reads the epoch's mean episode cost (0 here,
    as ours' first rollout of HalfCheetah)."""

    def store(self, *_: object, **__: object) -> None:
        return None

    def log(self, *_: object, **__: object) -> None:
        return None

    def get_stats(self, _key: str) -> list[float]:
        return [0.0]


def main(npz_path: str, out_path: str) -> None:
    warnings.filterwarnings("ignore")
    import py310_compat  # before Safety-Gymnasium: its dataclasses need Python 3.10's rule

    py310_compat.apply()
    import numpy as np
    import torch
    from gymnasium import spaces
    from omnisafe.algorithms.on_policy.pid_lagrange.cppo_pid import CPPOPID
    from omnisafe.common.buffer.onpolicy_buffer import OnPolicyBuffer
    from omnisafe.common.pid_lagrange import PIDLagrangian
    from omnisafe.models.actor_critic.constraint_actor_critic import ConstraintActorCritic
    from omnisafe.utils import distributed
    from omnisafe.utils.config import get_default_kwargs_yaml

    torch.set_num_threads(1)
    d = np.load(npz_path)
    obs, act = d["obs"], d["act"]
    n = len(obs)
    cfgs = get_default_kwargs_yaml("CPPOPID", "SafetyHalfCheetahVelocity-v1", "on-policy")
    cfgs.algo_cfgs.update_iters = int(d["passes"])
    cfgs.algo_cfgs.kl_early_stop = False
    cfgs.algo_cfgs.batch_size = int(d["batch_size"])
    cfgs.algo_cfgs.steps_per_epoch = n
    cfgs.algo_cfgs.clip = float(d["clip"])
    cfgs.algo_cfgs.max_grad_norm = float(d["max_grad_norm"])
    cfgs.algo_cfgs.critic_norm_coef = float(d["critic_norm_coef"])
    cfgs.model_cfgs.weight_initialization_mode = "kaiming_uniform"
    for net in ("actor", "critic"):
        cfgs.model_cfgs[net].hidden_sizes = [64, 64]
        cfgs.model_cfgs[net].activation = "tanh"
    cfgs.model_cfgs.actor.lr = float(d["actor_lr"])
    cfgs.model_cfgs.critic.lr = float(d["critic_lr"])
    cfgs.lagrange_cfgs.lagrangian_multiplier_init = float(d["lagrange"])
    obs_space = spaces.Box(-np.inf, np.inf, obs.shape[1:], np.float32)
    act_space = spaces.Box(-1.0, 1.0, act.shape[1:], np.float32)
    weights = {k[2:]: torch.as_tensor(d[k]) for k in d.files if k.startswith("w:")}

    kls: list[float] = []
    real_avg = distributed.dist_avg

    def recording_avg(value):  # type: ignore[no-untyped-def]
        out = real_avg(value)
        kls.append(float(out))
        return out

    distributed.dist_avg = recording_avg
    rows = []
    for s in range(int(d["shuffles"])):
        torch.manual_seed(1000 + s)
        ac = ConstraintActorCritic(obs_space, act_space, cfgs.model_cfgs, epochs=1)
        missing = set(ac.state_dict()) ^ set(weights)
        if missing:
            raise KeyError(f"weight names differ from OmniSafe's: {sorted(missing)}")
        ac.load_state_dict(weights)
        buf = OnPolicyBuffer(
            obs_space,
            act_space,
            n,
            cfgs.algo_cfgs.gamma,
            cfgs.algo_cfgs.lam,
            cfgs.algo_cfgs.lam_c,
            "gae",
            standardized_adv_r=True,
            standardized_adv_c=True,
        )
        for key in ("obs", "act", "logp", "adv_r", "target_value_r", "adv_c", "target_value_c"):
            buf.data[key] = torch.as_tensor(d[key]).reshape(buf.data[key].shape)
        buf.ptr = n
        algo = CPPOPID.__new__(CPPOPID)
        algo._cfgs = cfgs
        algo._actor_critic = ac
        algo._logger = _Logger()
        algo._lagrange = PIDLagrangian(**cfgs.lagrange_cfgs)
        algo._buf = buf
        kls.clear()
        algo._update()
        std = float(torch.exp(ac.actor.log_std).mean())
        rows += [
            {"side": "reference", "shuffle": s, "pass": i, "kl": kl, "policy_std": std}
            for i, kl in enumerate(kls, 1)
        ]
    Path(out_path).write_text(json.dumps({"rows": rows}))


if __name__ == "__main__":
    main(*sys.argv[1:3])
