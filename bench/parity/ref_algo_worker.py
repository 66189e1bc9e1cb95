"""Reference side of algo_parity.py; runs in the reference venv (OmniSafe 0.5.0).

    <reference python> bench/parity/ref_algo_worker.py ALGO ENV_ID CFG_JSON OUT_DIR [WINDOW]

Trains OmniSafe's `ALGO` (e.g. CPPOPID) on `ENV_ID` with the ``custom_cfgs`` in `CFG_JSON` (seed,
total steps, ... as algo_parity.py maps them) and writes to `OUT_DIR`:

* ``episodes.csv``: every training episode (end env step, return, cost, length), captured from what the
  adapter stores in OmniSafe's logger (``Metrics/EpRet`` ...; one env, so end steps are exact);
* ``curve.csv``: at each OmniSafe epoch end (``TotalEnvSteps``), the mean return/cost of the last
  `WINDOW` finished episodes (default 5, our SafetyLogger's window), beside OmniSafe's own logged
  ``Metrics/EpRet``/``EpCost`` (a 100-episode window, ``logger_cfgs.window_lens``) and its wall time.

Standalone on purpose: it imports nothing of this repository.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any


def _scalar(value: Any) -> float:
    return float(value.item() if hasattr(value, "item") else value)


def _non_default(algo: str, env_id: str, cfgs: dict[str, Any]) -> dict[str, list[Any]]:
    """Every option of `cfgs` whose value differs from OmniSafe's yaml default: {path: [default, ours]}."""
    from omnisafe.utils.config import get_default_kwargs_yaml

    algo_type = "off-policy" if algo.startswith(("SAC", "DDPG", "TD3")) else "on-policy"
    defaults = get_default_kwargs_yaml(algo, env_id, algo_type).todict()
    diffs: dict[str, list[Any]] = {}

    def walk(node: dict[str, Any], ref: dict[str, Any], prefix: str) -> None:
        for key, value in node.items():
            if isinstance(value, dict):
                walk(value, ref.get(key, {}), f"{prefix}{key}.")
            elif ref.get(key, "<missing>") != value:
                diffs[prefix + key] = [ref.get(key, "<missing>"), value]

    walk(cfgs, defaults, "")
    return diffs


def main(algo: str, env_id: str, cfg_path: str, out_dir: str, window: int = 5) -> None:
    """Train, then write ``episodes.csv`` and ``curve.csv``."""
    warnings.filterwarnings("ignore")
    import py310_compat  # before Safety-Gymnasium: its dataclasses need Python 3.10's rule

    py310_compat.apply()
    import omnisafe
    from omnisafe.common.logger import Logger

    episodes: list[tuple[float, float, float]] = []
    original_store = Logger.store

    def store(self: Logger, data: dict[str, Any] | None = None, /, **kwargs: Any) -> None:
        merged = {**(data or {}), **kwargs}
        if "Metrics/EpRet" in merged:
            episodes.append(tuple(_scalar(merged[f"Metrics/Ep{k}"]) for k in ("Ret", "Cost", "Len")))
        original_store(self, data, **kwargs)

    Logger.store = store  # type: ignore[method-assign]
    cfgs = json.loads(Path(cfg_path).read_text())
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "non_default_cfgs.json").write_text(json.dumps(_non_default(algo, env_id, cfgs), indent=1))
    t0 = time.time()
    agent = omnisafe.Agent(algo, env_id, custom_cfgs=cfgs)
    agent.learn()
    print(f"[reference] {algo} {env_id} seed {cfgs['seed']}: {time.time() - t0:.1f} s", flush=True)

    ends, total = [], 0.0
    with (out / "episodes.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["env_steps", "episode_return", "episode_cost", "episode_length"])
        for ret, cost, length in episodes:
            total += length
            ends.append(total)
            writer.writerow([int(total), ret, cost, int(length)])

    progress = max(
        Path(cfgs["logger_cfgs"]["log_dir"]).rglob("progress.csv"), key=lambda p: p.stat().st_mtime
    )
    with progress.open(newline="") as fh:
        epochs = list(csv.DictReader(fh))
    with (out / "curve.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(
            [
                "env_steps",
                "episodes",
                "episode_return",
                "episode_cost",
                "omnisafe_ep_ret",
                "omnisafe_ep_cost",
                "wall_time",
            ]
        )
        for row in epochs:
            step = float(row["TotalEnvSteps"])
            done = [e for e, end in zip(episodes, ends, strict=True) if end <= step][-window:]
            ret = sum(e[0] for e in done) / len(done) if done else math.nan
            cost = sum(e[1] for e in done) / len(done) if done else math.nan
            writer.writerow(
                [
                    int(step),
                    sum(end <= step for end in ends),
                    ret,
                    cost,
                    row.get("Metrics/EpRet"),
                    row.get("Metrics/EpCost"),
                    row.get("Time/Total"),
                ]
            )


if __name__ == "__main__":
    main(*sys.argv[1:5], *(int(a) for a in sys.argv[5:6]))
