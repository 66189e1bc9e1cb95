"""Entry point: stack chapter-4 training logs into one tidy CSV (one row per run x episode).

python -m chapters.ch4_formation.aggregate --out results/quick/ch4/fig4_5.csv RUN_DIR [RUN_DIR ...]
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from chapters.common.aggregate import run_cli

ID_COLUMNS = ("method", "stage", "scenario", "seed", "budget")


def tag(cfg: dict[str, Any], run: Path) -> dict[str, Any]:
    """A run's id columns from its resolved config."""
    return {col: cfg[col] for col in ID_COLUMNS}


def main(argv: list[str] | None = None) -> None:
    run_cli(tag, __doc__, argv)


if __name__ == "__main__":
    main()
