"""One plotting style for every figure, and the budget stamp that non-paper figures carry."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import seaborn as sns
from matplotlib.figure import Figure

from chapters.common.provenance import provenance_record, write_json_atomic


def set_style() -> None:
    """Seaborn's paper context on a white grid, colour-blind palette, embedded TrueType fonts."""
    sns.set_theme(context="paper", style="whitegrid", palette="colorblind")
    plt.rcParams.update({"pdf.fonttype": 42, "ps.fonttype": 42, "figure.dpi": 120})


def stamp_budget(fig: Figure, budget_name: str, detail: str) -> None:
    """Write the budget on the figure itself unless it is the paper's."""
    if budget_name == "paper":
        return
    fig.text(
        0.5,
        0.003,
        f"Reduced budget, not the paper's: {detail}",
        ha="center",
        va="bottom",
        fontsize=8,
        color="firebrick",
    )


def save_figure(fig: Figure, path: str | Path, provenance: dict[str, Any]) -> Path:
    """Save `fig` (format from the suffix) with a `<name>.provenance.json` beside it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = provenance_record(provenance)
    meta = {"Subject": f"budget={provenance.get('budget')} config_hash={record['config_hash']}"}
    fig.savefig(path, bbox_inches="tight", metadata=meta if path.suffix == ".pdf" else None)
    plt.close(fig)
    write_json_atomic(provenance_path(path), record)
    return path


def provenance_path(figure: str | Path) -> Path:
    """Where the provenance of a figure or table lives: next to it, `.provenance.json`."""
    figure = Path(figure)
    return figure.with_name(figure.stem + ".provenance.json")
