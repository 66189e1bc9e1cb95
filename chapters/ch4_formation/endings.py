r"""How do a chapter-4 policy's episodes end? Roll out a saved agent behind its training env (issue 18).

The learnability runs end most episodes by the stuck rule (30 steps without moving) even late in
training. This tells, for every stuck or collision ending, whether the policy asked to stand (its RL speed
command near 0) or the filter stopped it (RL speed > 0, executed speed near 0), from the robot whose rule
fired, over the `window` steps before the ending (default: the env's own stuck rule, `stuck_steps`):

    python -m chapters.ch4_formation.endings RUN/model.pt --method maddpg_mpc [--stage stage1] \
        [--episodes 20] [--max-steps 500] [--stochastic] [--out endings.csv]

One row per episode: the ending (`stuck`, `collision`, `truncated`), goals, the firing robot, its mean
RL and executed speed and mean |v_RL - v_MPC| over the window, its clearance (centre to obstacle or wall
surface) and nearest-neighbour distance at the end, and the centroid-goal distance. `--stochastic` acts as
in training (exploration on), the default as in the tests (deterministic).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from chapters.ch4_formation.config import DEFAULT_CONFIG, Ch4Config, load_config
from chapters.ch4_formation.methods import load_agent, make_env


def _ending(info: dict[str, Any], terminated: bool) -> str:
    if info.get("collision"):
        return "collision"
    if info.get("stuck"):
        return "stuck"
    return "terminated" if terminated else "truncated"


def rollout_endings(
    agent: Any,
    cfg: Ch4Config,
    scenario: str,
    use_filter: bool,
    episodes: int,
    max_steps: int,
    deterministic: bool = True,
    seed: int = 0,
    window: int | None = None,
) -> pd.DataFrame:
    """Roll out `agent` for `episodes` episodes and describe how each ended (one row per episode); the
    speeds are averaged over the last `window` steps (None: the env's stuck rule, `stuck_steps`)."""
    env = make_env(cfg, scenario, use_filter, max_steps=max_steps)
    window = env.unwrapped.config.stuck_steps if window is None else window
    if episodes < 1 or max_steps < 1 or window < 1:
        raise ValueError(
            f"episodes, max_steps and window must be >= 1, got {episodes}, {max_steps}, {window}"
        )
    rows = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        rl_v, ex_v, length = [], [], 0
        done, terminated, info = False, False, {}
        while not done:
            action = np.asarray(agent.act(obs, deterministic=deterministic), dtype=float).reshape(-1, 2)
            obs, _, terminated, truncated, info = env.step(action)
            executed = np.asarray(info.get("executed_action", action), dtype=float).reshape(-1, 2)
            rl_v.append(action[:, 0])
            ex_v.append(executed[:, 0])
            length += 1
            done = terminated or truncated
        fired = np.flatnonzero(np.asarray(info["agent_dones"]) > 0)
        ending = _ending(info, terminated)
        # the firing robot, or (truncated) the one that moved least over the window
        tail_rl, tail_ex = np.asarray(rl_v[-window:]), np.asarray(ex_v[-window:])
        robot = (
            int(fired[0])
            if ending in ("stuck", "collision") and fired.size
            else int(tail_ex.mean(0).argmin())
        )
        rows.append(
            {
                "episode": ep,
                "length": length,
                "ending": ending,
                "goals": int(info.get("goals", 0)),
                "robot": robot,
                "robots_fired": int(fired.size) if ending in ("stuck", "collision") else 0,
                "rl_speed": float(tail_rl[:, robot].mean()),
                "executed_speed": float(tail_ex[:, robot].mean()),
                "speed_cut": float(np.abs(tail_rl[:, robot] - tail_ex[:, robot]).mean()),
                "clearance": float(np.asarray(info["clearance"])[robot]),
                "neighbour_distance": float(np.asarray(info["min_robot_distance"])[robot]),
                "centroid_goal_distance": float(info["centroid_goal_distance"]),
                "formation_error": float(info["formation_error"]),
            }
        )
    return pd.DataFrame(rows)


def summarise(rows: pd.DataFrame, stand: float = 0.05) -> dict[str, Any]:
    """Counts of endings, and of stuck endings where the policy asked to stand (RL speed < `stand` m/s)."""
    stuck = rows[rows["ending"] == "stuck"]
    return {
        "episodes": len(rows),
        "endings": rows["ending"].value_counts().to_dict(),
        "stuck_policy_stands": int((stuck["rl_speed"] < stand).sum()),
        "stuck_filter_stops": int(((stuck["rl_speed"] >= stand) & (stuck["executed_speed"] < stand)).sum()),
        "stand_threshold_m_s": stand,
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", help="a chapter-4 model.pt (a run's, or one in its ckpt/step_*/)")
    p.add_argument("--method", required=True, help="the method that trained it (ch4.yaml methods)")
    p.add_argument("--stage", default="stage1")
    p.add_argument("--config", default=str(DEFAULT_CONFIG))
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument(
        "--max-steps", type=int, default=500, help="episode cap (the quick and evidence levels' 500)"
    )
    p.add_argument("--stochastic", action="store_true", help="act with exploration, as in training")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="write the rows as CSV")
    args = p.parse_args(argv)
    cfg = load_config(args.config)
    try:
        m, st = cfg.trained_method(args.method), cfg.stage(args.stage)
    except ValueError as exc:
        raise SystemExit(str(exc)) from None
    assert m.algo is not None
    agent = load_agent(m.algo, Path(args.model))
    rows = rollout_endings(
        agent, cfg, st.scenario, bool(m.train_filter), args.episodes, args.max_steps,
        deterministic=not args.stochastic, seed=args.seed,
    )  # fmt: skip
    print(rows.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
    print(summarise(rows))
    if args.out:
        rows.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
