r"""Does a chapter-4 training run visibly learn? Windowed episode statistics of `train.csv` (issue 18).

"Visibly learns" (the issue's criterion) means fewer stuck or collision endings and a falling formation
error. Both are compared between the first and the last `frac` of a run's episodes, each difference
with a 95 % bootstrap interval over episodes (pooled over the runs given, e.g. the seeds):

    python -m chapters.ch4_formation.learnability RUN1/train.csv [RUN2/train.csv ...] \
        [--window 2000] [--frac 0.25] [--budgets 150000,200000] [--out learnability.json]

It prints one row per `window` env steps (episodes ending in it: rate of stuck and collision endings,
goals per episode, mean formation error, mean return) and the verdict: `learns` when both the bad-ending
rate and the formation error fall with intervals excluding 0, `not visible` otherwise; pooled over the
runs and per run (`runs_learning`: on how many of them the rule holds alone). `--budgets` applies the
rule to each run's first N env steps, i.e. what a run of N steps would have shown.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from chapters.common.intervals import diff_interval

METRICS = ("bad_ending", "formation_error")  # lower is better for both


def load_episodes(paths: list[str | Path]) -> pd.DataFrame:
    """The episode rows of one or more ch4 `train.csv`, with `run` (the file's index) and `bad_ending`."""
    frames = []
    for i, path in enumerate(paths):
        df = pd.read_csv(path)
        missing = {"step", "collision", "stuck", "formation_error", "goals", "return"} - set(df.columns)
        if missing:
            raise ValueError(f"{path} is not a chapter-4 train.csv: missing columns {sorted(missing)}")
        frames.append(df.assign(run=i))
    out = pd.concat(frames, ignore_index=True)
    return out.assign(bad_ending=((out["collision"] > 0) | (out["stuck"] > 0)).astype(float))


def windows(episodes: pd.DataFrame, window: int) -> pd.DataFrame:
    """Per `window` env steps: episodes ending there, bad-ending rate, goals, formation error, return."""
    if window < 1:
        raise ValueError(f"window must be >= 1 env step, got {window}")
    w = episodes.assign(window_end=((episodes["step"] - 1) // window + 1) * window)
    return (
        w.groupby("window_end")
        .agg(
            episodes=("step", "size"),
            bad_ending=("bad_ending", "mean"),
            collision=("collision", "mean"),
            stuck=("stuck", "mean"),
            goals=("goals", "mean"),
            formation_error=("formation_error", "mean"),
            episode_return=("return", "mean"),
        )
        .reset_index()
    )


def _compare(first: pd.DataFrame, last: pd.DataFrame, n_boot: int, seed: int) -> dict:
    """Last minus first window per metric with its 95 % interval, and whether all of them fall."""
    out: dict = {"episodes_first": len(first), "episodes_last": len(last)}
    falls = []
    for m in METRICS:
        # last - first, from the interval of first - last (so the first window is resampled first)
        rise = diff_interval(first[m].to_numpy(float), last[m].to_numpy(float), n_boot=n_boot, seed=seed)
        out[m] = {
            "first": float(first[m].mean()),
            "last": float(last[m].mean()),
            "diff": -rise.mean,
            "ci95": [-rise.hi, -rise.lo],
        }
        falls.append(-rise.lo < 0)
    out["verdict"] = "learns" if all(falls) else "not visible"
    return out


def verdict(episodes: pd.DataFrame, frac: float = 0.25, n_boot: int = 2000, seed: int = 0) -> dict:
    """First vs last `frac` of each run's episodes, pooled over runs and per run (`per_run`, so a
    pooled "learns" carried by one seed shows): differences with 95 % intervals over episodes."""
    if not 0 < frac <= 0.5:
        raise ValueError(f"frac must lie in (0, 0.5], got {frac}")
    parts: dict[str, list[pd.DataFrame]] = {"first": [], "last": []}
    per_run = []
    for run_id, run in episodes.sort_values("step").groupby("run"):
        k = max(1, round(frac * len(run)))
        if len(run) < 2 * k:
            continue
        first, last = run.iloc[:k], run.iloc[-k:]
        parts["first"].append(first)
        parts["last"].append(last)
        run_info = {"run": int(run_id), "last_step": int(run["step"].max())}
        per_run.append(run_info | _compare(first, last, n_boot, seed))
    if not parts["first"]:
        return {"verdict": "undetermined", "reason": "fewer than 2 episodes per run"}
    out = {"frac": frac} | _compare(pd.concat(parts["first"]), pd.concat(parts["last"]), n_boot, seed)
    out["runs_learning"] = f"{sum(r['verdict'] == 'learns' for r in per_run)} of {len(per_run)}"
    out["per_run"] = per_run
    return out


def by_budget(episodes: pd.DataFrame, budgets: list[int], frac: float = 0.25) -> pd.DataFrame:
    """The rule on each run's first `budget` env steps: what a run of that length would have shown
    (valid because no ch4 schedule reads `total_timesteps`); runs that end earlier are left out."""
    rows = []
    last = episodes.groupby("run")["step"].max()
    for budget in sorted(budgets):
        long_enough = last.index[last >= budget]
        pre = episodes[episodes["run"].isin(long_enough) & (episodes["step"] <= budget)]
        if pre.empty:
            rows.append({"budget": budget, "runs": len(long_enough), "verdict": "undetermined"})
            continue
        v = verdict(pre, frac)
        row = {"budget": budget, "runs": len(long_enough), "verdict": v["verdict"]}
        row["runs_learning"] = v.get("runs_learning")
        for m in METRICS:
            if m in v:
                row |= {f"{m}_diff": v[m]["diff"], f"{m}_lo": v[m]["ci95"][0], f"{m}_hi": v[m]["ci95"][1]}
        rows.append(row)
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("csv", nargs="+", help="chapter-4 train.csv files (one per seed)")
    p.add_argument("--window", type=int, default=2000, help="env steps per table row")
    p.add_argument("--frac", type=float, default=0.25, help="share of each run's episodes compared")
    p.add_argument("--budgets", default="", help="comma-separated env steps: the rule on each prefix")
    p.add_argument("--out", default=None, help="write the windows and the verdict as JSON")
    args = p.parse_args(argv)
    try:
        budgets = [int(b) for b in args.budgets.split(",") if b.strip()]
    except ValueError:
        p.error(f"--budgets takes comma-separated integers (env steps), got {args.budgets!r}")
    episodes = load_episodes(args.csv)
    table, result = windows(episodes, args.window), verdict(episodes, args.frac)
    print(table.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
    print(json.dumps(result, indent=1))
    if budgets:
        prefixes = by_budget(episodes, budgets, args.frac)
        print(prefixes.to_string(index=False, float_format=lambda x: f"{x:.3f}"))
        result["by_budget"] = prefixes.to_dict("records")
    if args.out:
        Path(args.out).write_text(json.dumps({"windows": table.to_dict("records"), **result}, indent=1))


if __name__ == "__main__":
    main()
