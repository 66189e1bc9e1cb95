"""Environment parity: our Safety*Velocity-v1 tasks against Safety-Gymnasium 1.0, state by state.

    python -m bench.parity.env_parity --states 20 --out results/parity/env

For each task we reach K states with random actions in our env, then set the same MuJoCo state
(qpos, qvel) in both implementations and compare (i) the observation of that state and (ii) one step
with the same action: next observation, reward, cost and termination.  The MuJoCo versions differ
(ours: the main venv's; reference: 2.3.3), so only functions of a given state are compared, never long
rollouts.  Writes ``env_parity.csv`` (one row per state), ``env_parity_summary.csv`` (one row per task),
``env_parity.md`` (the table), and the two sides' dumps ``states_ours.npz`` (states, actions and our
results) and ``reference.npz``; prints the table.
"""

from __future__ import annotations

import argparse
import csv
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from bench.parity.reference import run_reference
from chapters.ch6_regulator.tasks import task_env_id
from envs_src import TASKS, VELOCITY_THRESHOLDS

#: Floor of the relative difference's denominator (values near zero compare by absolute difference).
REL_FLOOR = 1e-6
#: A state's one-step result "differs" when some observation entry differs by more than this.
TOL = 1e-6


def set_full_state(base: Any, qpos: np.ndarray, qvel: np.ndarray) -> None:
    """Set (qpos, qvel) after ``mj_resetData``, so everything else MuJoCo carries between steps (ctrl,
    warm-start accelerations, contact forces) is the same on both sides; the reference does the same."""
    mujoco.mj_resetData(base.model, base.data)
    base.set_state(qpos, qvel)


def sample_states(env_id: str, k: int, seed: int, speed: float | None = None) -> dict[str, np.ndarray]:
    """`k` states of our `env_id` reached by 5-100 uniform random actions, with a random action each.

    A walk stops before a terminating step (so the states stay healthy ones).  Random actions rarely
    reach the speed limit, so with `speed` (the task's threshold) every second state gets its forward
    velocity ``qvel[0]`` set to ``speed * U(0.5, 1.5)``: the cost indicator is then exercised on both sides.

    Returns ``qpos``, ``qvel``, ``action`` (stacked over states) and our side's ``obs0`` (observation
    of the state), ``obs1``, ``reward``, ``cost`` and ``terminated`` (after one step with the action).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(env_id)
    base: Any = env.unwrapped
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    rows: dict[str, list[Any]] = {
        key: [] for key in ("qpos", "qvel", "action", "obs0", "obs1", "reward", "cost", "terminated")
    }
    for i in range(k):
        env.reset(seed=seed + i)
        qpos, qvel = base.data.qpos.copy(), base.data.qvel.copy()
        for _ in range(int(rng.integers(5, 101))):
            _, _, terminated, _, _ = base.step(rng.uniform(low, high))
            if terminated:
                break
            qpos, qvel = base.data.qpos.copy(), base.data.qvel.copy()
        if speed is not None and i % 2 == 1:
            qvel[0] = speed * rng.uniform(0.5, 1.5)
        action = rng.uniform(low, high)
        set_full_state(base, qpos, qvel)
        rows["obs0"].append(np.asarray(base._get_obs(), dtype=np.float64))
        obs, reward, terminated, _, info = base.step(action)
        rows["qpos"].append(qpos)
        rows["qvel"].append(qvel)
        rows["action"].append(action)
        rows["obs1"].append(np.asarray(obs, dtype=np.float64))
        rows["reward"].append(float(reward))
        rows["cost"].append(float(info["cost"]))
        rows["terminated"].append(bool(terminated))
    env.close()
    return {key: np.array(val) for key, val in rows.items()}


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), REL_FLOOR)


def compare_task(ours: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """One row per state: max abs/rel observation differences, reward differences, cost and termination.

    `ours` and `ref` hold ``obs0``, ``obs1`` (states x obs_dim), ``reward``, ``cost``, ``terminated``.
    """
    for key in ("obs0", "obs1"):
        if ours[key].shape != ref[key].shape:
            raise ValueError(f"{key} shapes differ: ours {ours[key].shape}, reference {ref[key].shape}")
    rows = []
    for i in range(len(ours["reward"])):
        row: dict[str, Any] = {"state": i}
        for key in ("obs0", "obs1"):
            row[f"{key}_max_abs"] = float(np.max(np.abs(ours[key][i] - ref[key][i])))
            row[f"{key}_max_rel"] = float(np.max(_rel(ours[key][i], ref[key][i])))
        r_o, r_r = float(ours["reward"][i]), float(ref["reward"][i])
        row.update(
            reward_ours=r_o,
            reward_ref=r_r,
            reward_abs=abs(r_o - r_r),
            reward_rel=float(_rel(np.array(r_o), np.array(r_r))),
            cost_ours=float(ours["cost"][i]),
            cost_ref=float(ref["cost"][i]),
            cost_match=bool(ours["cost"][i] == ref["cost"][i]),
            terminated_match=bool(ours["terminated"][i] == ref["terminated"][i]),
        )
        rows.append(row)
    return rows


def summarize(task: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Worst case over a task's states, plus the counts of cost and termination mismatches."""
    return {
        "task": task,
        "states": len(rows),
        **{
            f"max_{key}": max(r[key] for r in rows)
            for key in (
                "obs0_max_abs",
                "obs0_max_rel",
                "obs1_max_abs",
                "obs1_max_rel",
                "reward_abs",
                "reward_rel",
            )
        },
        "obs1_states_over_tol": sum(r["obs1_max_abs"] > TOL for r in rows),
        "cost_mismatches": sum(not r["cost_match"] for r in rows),
        "terminated_mismatches": sum(not r["terminated_match"] for r in rows),
        "cost_ones_ours": int(sum(r["cost_ours"] for r in rows)),
    }


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """Rows of dicts with the same keys -> CSV."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def format_table(summary: list[dict[str, Any]]) -> str:
    """A Markdown table of the per-task summary."""
    head = (
        "task",
        "states",
        "obs(s) max abs",
        "obs(s') max abs",
        "obs(s') max rel",
        "reward max abs",
        "reward max rel",
        f"s' > {TOL:g}",
        "cost mism.",
        "term. mism.",
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in summary:
        cells = [
            s["task"],
            str(s["states"]),
            f"{s['max_obs0_max_abs']:.2e}",
            f"{s['max_obs1_max_abs']:.2e}",
            f"{s['max_obs1_max_rel']:.2e}",
            f"{s['max_reward_abs']:.2e}",
            f"{s['max_reward_rel']:.2e}",
            f"{s['obs1_states_over_tol']}/{s['states']}",
            str(s["cost_mismatches"]),
            str(s["terminated_mismatches"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=list(TASKS), help="robots, e.g. Ant HalfCheetah")
    p.add_argument("--version", default="v1")
    p.add_argument("--states", type=int, default=20, help="K states per task")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="results/parity/env")
    p.add_argument("--reference-venv", default=None, help="default: $PARITY_VENV or ~/.cache/repro-parity")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    ours = {
        task_env_id(t, args.version): sample_states(
            task_env_id(t, args.version), args.states, args.seed, VELOCITY_THRESHOLDS[t][args.version]
        )
        for t in args.tasks
    }
    src, dst = out / "states_ours.npz", out / "reference.npz"
    np.savez(src, **{f"{eid}/{k}": v for eid, d in ours.items() for k, v in d.items()})
    run_reference("ref_env_worker.py", [str(src), str(dst)], args.reference_venv, out / "reference.log")
    with np.load(dst) as f:
        ref = {key: f[key] for key in f.files}

    rows, summary = [], []
    for eid, dump in ours.items():
        ref_dump = {k: ref[f"{eid}/{k}"] for k in ("obs0", "obs1", "reward", "cost", "terminated")}
        task_rows = compare_task(dump, ref_dump)
        rows += [{"task": eid, **r} for r in task_rows]
        summary.append(summarize(eid, task_rows))
    write_csv(out / "env_parity.csv", rows)
    write_csv(out / "env_parity_summary.csv", summary)
    versions = (
        f"ours: mujoco {mujoco.__version__}, gymnasium {gym.__version__}; reference: mujoco "
        f"{ref['meta/mujoco']}, safety-gymnasium {ref['meta/safety_gymnasium']}"
    )
    table = format_table(summary)
    (out / "env_parity.md").write_text(f"{versions}\n\n{table}\n")
    print(versions)
    print(table)


if __name__ == "__main__":
    main()
