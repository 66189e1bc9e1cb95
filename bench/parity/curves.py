"""Learning curves of both sides of an algorithm-parity run: merge, final-window summary, verdict, plot.

``python -m bench.parity.curves DIR [DIR ...]`` redraws ``DIR/curves.png`` from a run's committed
``curves.csv`` and ``summary.json`` (e.g. every folder under ``bench/parity/measured/``), no rerun needed.

A curve row is ``(side, seed, env_steps, episode_return, episode_cost)``; ``side`` is ``ours`` or
``reference``.  Each side logs a running mean over its recent episodes (ours: the last 5, OmniSafe:
``Metrics/EpRet`` over its logger window), so the final window averages those rows.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from chapters.common.intervals import diff_interval

COLUMNS: tuple[str, ...] = ("side", "seed", "env_steps", "episode_return", "episode_cost")
SIDES: tuple[str, ...] = ("ours", "reference")
METRICS: tuple[str, ...] = ("episode_return", "episode_cost")
Row = dict[str, Any]


def read_curve(
    path: str | Path, side: str, seed: int, step_col: str, return_col: str, cost_col: str
) -> list[Row]:
    """One run's log as curve rows (columns named by the caller; NaN rows, e.g. before the first episode
    ends, are kept so both sides show the same x range)."""
    with Path(path).open(newline="") as fh:
        return [_row(side, seed, r[step_col], r.get(return_col), r.get(cost_col)) for r in csv.DictReader(fh)]


def _row(side: str, seed: int | str, steps: str, ret: str | None, cost: str | None) -> Row:
    return {
        "side": side,
        "seed": int(seed),
        "env_steps": int(float(steps)),
        "episode_return": _float(ret),
        "episode_cost": _float(cost),
    }


def read_merged(path: str | Path) -> list[Row]:
    """A merged ``curves.csv`` (as `write_curves` wrote it) back as curve rows."""
    with Path(path).open(newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(
                f"{path}: not a parity curves.csv, missing columns {missing}; expected {list(COLUMNS)}"
            )
        rows = [_row(*(r[c] for c in COLUMNS)) for r in reader]
    bad = sorted({r["side"] for r in rows} - set(SIDES))
    if bad:
        raise ValueError(f"{path}: unknown side(s) {bad}; valid: {list(SIDES)}")
    return rows


def _float(value: str | None) -> float:
    try:
        return float(value) if value not in (None, "") else math.nan
    except ValueError:
        return math.nan


def merge(*curves: list[Row]) -> list[Row]:
    """All rows, sorted by side, seed and env step."""
    rows = [r for c in curves for r in c]
    return sorted(rows, key=lambda r: (SIDES.index(r["side"]), r["seed"], r["env_steps"]))


def write_curves(path: str | Path, rows: list[Row]) -> None:
    """The merged CSV with exactly `COLUMNS`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(COLUMNS), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def final_window(rows: list[Row], frac: float = 0.1) -> dict[str, dict[int, dict[str, float]]]:
    """Per side and seed, the NaN-ignoring mean of each metric over the rows in the last `frac` of that
    run's env steps (at least its last logged row)."""
    runs: dict[tuple[str, int], list[Row]] = defaultdict(list)
    for r in rows:
        runs[(r["side"], r["seed"])].append(r)
    out: dict[str, dict[int, dict[str, float]]] = defaultdict(dict)
    for (side, seed), run in runs.items():
        last = max(r["env_steps"] for r in run)
        window = [r for r in run if r["env_steps"] >= (1.0 - frac) * last]
        out[side][seed] = {m: _nanmean([r[m] for r in window]) for m in METRICS}
    return dict(out)


def _nanmean(values: list[float]) -> float:
    finite = [v for v in values if not math.isnan(v)]
    return float(np.mean(finite)) if finite else math.nan


def summarize(rows: list[Row], frac: float = 0.1) -> dict[str, Any]:
    """Final-window means, per-side seed ranges and the verdict per metric.

    The verdict for a metric is ``True`` when our seed mean lies within [min, max] of the reference's
    seeds, ``False`` when it does not, and ``None`` when the reference has fewer than two finite seeds
    (no spread to compare with).  ``within_reference_spread`` is ``"yes"`` only if both metrics are
    within, ``"no"`` if either is outside, otherwise ``"undetermined"``.
    """
    fw = final_window(rows, frac)
    sides: dict[str, Any] = {}
    for side, seeds in fw.items():
        sides[side] = {"per_seed": {str(s): v for s, v in sorted(seeds.items())}}
        for m in METRICS:
            vals = [v[m] for v in seeds.values() if not math.isnan(v[m])]
            sides[side][m] = {
                "mean": float(np.mean(vals)) if vals else math.nan,
                "min": float(np.min(vals)) if vals else math.nan,
                "max": float(np.max(vals)) if vals else math.nan,
                "n_seeds": len(vals),
            }
    verdict: dict[str, bool | None] = {}
    for m in METRICS:
        ours, ref = sides.get("ours", {}).get(m), sides.get("reference", {}).get(m)
        if not ours or not ref or ref["n_seeds"] < 2 or math.isnan(ours["mean"]):
            verdict[m] = None
        else:
            verdict[m] = bool(ref["min"] <= ours["mean"] <= ref["max"])
    if all(v is True for v in verdict.values()):
        overall = "yes"
    elif any(v is False for v in verdict.values()):
        overall = "no"
    else:
        overall = "undetermined"
    difference = {m: mean_difference(fw, m) for m in METRICS}
    return {
        "final_window_frac": frac,
        "sides": sides,
        "within": verdict,
        "within_reference_spread": overall,
        "difference": difference,
    }


def mean_difference(
    fw: dict[str, dict[int, dict[str, float]]], metric: str, n_boot: int = 10_000, seed: int = 0
) -> dict[str, Any]:
    """Ours' seed mean minus the reference's, with a 95 % percentile bootstrap interval (seeds resampled
    within each side) and whether it includes 0.  The min-max verdict asks whether ours looks like one
    more reference seed; this asks whether the two sides' means are told apart at this many seeds
    (with 3 seeds a side the interval is coarse: it is reported beside the verdict, not instead of it)."""
    vals = {side: [v[metric] for v in fw.get(side, {}).values()] for side in SIDES}
    diff = diff_interval(vals["ours"], vals["reference"], n_boot=n_boot, seed=seed)
    if math.isnan(diff.lo):
        return {"mean": math.nan, "lo": math.nan, "hi": math.nan, "includes_zero": None}
    return {"mean": diff.mean, "lo": diff.lo, "hi": diff.hi, "includes_zero": diff.includes_zero}


def side_band(
    rows: list[Row], side: str, metric: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(steps, mean, min, max) of `metric` over `side`'s seeds, each seed interpolated onto the union of
    that side's logged steps (finite values only; the grid stops where the shortest seed stops)."""
    seeds: dict[int, list[Row]] = defaultdict(list)
    for r in rows:
        if r["side"] == side and not math.isnan(r[metric]):
            seeds[r["seed"]].append(r)
    if not seeds:
        empty = np.array([])
        return empty, empty, empty, empty
    grid = np.unique([r["env_steps"] for run in seeds.values() for r in run])
    lo = max(min(r["env_steps"] for r in run) for run in seeds.values())
    hi = min(max(r["env_steps"] for r in run) for run in seeds.values())
    grid = grid[(grid >= lo) & (grid <= hi)]
    ys = np.array(
        [
            np.interp(grid, [r["env_steps"] for r in run], [r[metric] for r in run])
            for run in (sorted(v, key=lambda r: r["env_steps"]) for v in seeds.values())
        ]
    )
    return grid, ys.mean(axis=0), ys.min(axis=0), ys.max(axis=0)


def plot(rows: list[Row], path: str | Path, title: str, cost_limit: float | None = None) -> None:
    """Return and episode cost against env steps: each side's seed mean with its min-max band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, metric in zip(axes, METRICS, strict=True):
        for side, color in zip(SIDES, ("tab:blue", "tab:orange"), strict=True):
            x, mean, lo, hi = side_band(rows, side, metric)
            if len(x) == 0:
                continue
            n = len({r["seed"] for r in rows if r["side"] == side})
            ax.plot(x, mean, color=color, label=f"{side} ({n} seed{'s' if n > 1 else ''})")
            ax.fill_between(x, lo, hi, color=color, alpha=0.2, linewidth=0)
        if metric == "episode_cost" and cost_limit is not None:
            ax.axhline(cost_limit, color="gray", linestyle="--", linewidth=1, label="cost limit")
        ax.set_xlabel("env steps")
        ax.set_ylabel(metric.replace("_", " "))
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def replot(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Redraw a parity run's plot from its ``curves.csv``, titled from its ``summary.json`` (algorithm,
    reference, task, steps); the cost limit line comes from the recorded config when it names one."""
    run_dir = Path(run_dir)
    csv_path, summary_path = run_dir / "curves.csv", run_dir / "summary.json"
    for f in (csv_path, summary_path):
        if not f.is_file():
            raise FileNotFoundError(f"{f} not found: a parity run folder holds curves.csv and summary.json")
    s = json.loads(summary_path.read_text())
    sb3 = (s.get("our_config") or {}).get("sb3") or {}
    limit = sb3.get("cost_limit", sb3.get("safety_budget"))
    title = f"{s['algo']} vs OmniSafe {s['reference_algo']} on {s['env_id']}, {int(s['steps']):,} steps"
    target = Path(out) if out is not None else run_dir / "curves.png"
    plot(read_merged(csv_path), target, title, None if limit is None else float(limit))
    return target


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description="Redraw parity plots from committed curves.csv + summary.json.")
    p.add_argument("run_dirs", nargs="+", help="parity run folders, e.g. bench/parity/measured/*/")
    p.add_argument(
        "--out-dir", default=None, help="write <out-dir>/<run name>.png instead of <run>/curves.png"
    )
    args = p.parse_args(argv)
    for d in args.run_dirs:
        out = None if args.out_dir is None else Path(args.out_dir) / f"{Path(d).resolve().name}.png"
        print(replot(d, out))


if __name__ == "__main__":
    main()
