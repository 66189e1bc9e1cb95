"""Entry point: stack the training logs of many runs into one tidy CSV (one row per run x logged step).

python -m chapters.ch6_regulator.aggregate --out results/quick/ch6/fig6_3.csv RUN_DIR [RUN_DIR ...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from chapters.ch6_regulator.variants import RunName
from chapters.common.provenance import provenance_record, write_json_atomic

ID_COLUMNS = ("method", "variant", "task", "seed", "budget")


def aggregate(run_dirs: list[Path]) -> pd.DataFrame:
    """Concatenate `train.csv` of each run, tagged with method, task, seed and budget from its provenance."""
    frames = []
    for run in run_dirs:
        prov = json.loads((run / "provenance.json").read_text())
        df = pd.read_csv(run / "train.csv")
        cfg = prov["config"]
        variant = RunName(
            cfg["method"], list(cfg.get("overrides") or []), float(cfg.get("noise") or 0.0)
        ).variant
        ids = (cfg["method"], variant, cfg["task"], cfg["seed"], cfg["budget"])
        for i, (col, value) in enumerate(zip(ID_COLUMNS, ids, strict=True)):
            df.insert(i, col, value)
        frames.append(df)
    if not frames:
        raise ValueError("no run directories given")
    return pd.concat(frames, ignore_index=True)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True)
    p.add_argument("runs", nargs="+", type=Path, help="run directories (or files inside them)")
    args = p.parse_args(argv)
    runs = sorted({r if r.is_dir() else r.parent for r in args.runs})
    df = aggregate(runs)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(out, index=False)
    write_json_atomic(
        out.with_name(out.stem + ".provenance.json"),
        provenance_record(
            {"runs": [str(r) for r in runs]},
            budget=sorted(df["budget"].unique().tolist()),
            seeds=sorted(int(s) for s in df["seed"].unique()),
            run_config_hashes={
                str(r): json.loads((r / "provenance.json").read_text())["config_hash"] for r in runs
            },
        ),
    )


if __name__ == "__main__":
    main()
