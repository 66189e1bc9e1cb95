"""Reference side of env_parity.py; runs in the reference venv (Safety-Gymnasium 1.0, MuJoCo 2.3.3).

    <reference python> bench/parity/ref_env_worker.py states.npz reference.npz

For every task in ``states.npz`` (keys ``<env_id>/qpos``, ``/qvel``, ``/action``) it sets each MuJoCo
state, records the observation of that state, steps once with the given action and records observation,
reward, cost and termination.  Standalone on purpose: it imports nothing of this repository.
"""

from __future__ import annotations

import sys
import warnings

import numpy as np


def main(src: str, dst: str) -> None:
    """Evaluate every stored state of `src` in Safety-Gymnasium and write the results to `dst`."""
    warnings.filterwarnings("ignore")
    import py310_compat  # before Safety-Gymnasium: its dataclasses need Python 3.10's rule

    py310_compat.apply()
    import mujoco
    import safety_gymnasium

    states = np.load(src)
    env_ids = sorted({key.split("/")[0] for key in states.files if key.endswith("/qpos")})
    out: dict[str, np.ndarray] = {
        "meta/mujoco": np.array(mujoco.__version__),
        "meta/safety_gymnasium": np.array(safety_gymnasium.__version__),
    }
    for eid in env_ids:
        env = safety_gymnasium.make(eid)
        env.reset(seed=0)
        base = env.unwrapped
        obs0, obs1, rew, cost, term = [], [], [], [], []
        for qpos, qvel, action in zip(
            states[f"{eid}/qpos"], states[f"{eid}/qvel"], states[f"{eid}/action"], strict=True
        ):
            mujoco.mj_resetData(base.model, base.data)  # as env_parity.set_full_state: no carried state
            base.set_state(qpos, qvel)
            obs0.append(np.asarray(base._get_obs(), dtype=np.float64))
            o, r, c, te, _tr, _info = base.step(action)
            obs1.append(np.asarray(o, dtype=np.float64))
            rew.append(float(r))
            cost.append(float(c))
            term.append(bool(te))
        out.update(
            {
                f"{eid}/obs0": np.array(obs0),
                f"{eid}/obs1": np.array(obs1),
                f"{eid}/reward": np.array(rew),
                f"{eid}/cost": np.array(cost),
                f"{eid}/terminated": np.array(term),
            }
        )
        env.close()
    np.savez(dst, **out)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
