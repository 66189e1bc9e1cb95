"""The chapter notebooks 3-5 execute headless on the smoke artefacts: every artefact found, every figure
drawn, the live demo run (with the trained smoke model where the chapter has one)."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import build_smoke

REPO = Path(__file__).resolve().parents[1]

#: per notebook: the smoke targets it reads, the figures it draws (re-plotted panels + the demo), and lines
#: its live demo prints when it behaves as the chapter says
NOTEBOOKS = {
    "ch3": (
        ("ch3", "results/smoke/ch3/reproduction.md"),
        4,  # Fig. 3.5a-c + the teacher's horizons
        ("MPC teacher: goal reached after", "0 failed solves"),
    ),
    "ch4": (
        ("ch4", "results/smoke/ch4/reproduction.md"),
        3,  # Figs. 4.5, 4.6 + the two runs
        ("trained ours (stage 2, seed 0) with the filter: no collision after 200 steps", "minimum clearance"),
    ),
    "ch5": (
        ("ch5", "results/smoke/ch5/reproduction.md"),
        3,  # Figs. 5.3, 5.4 + the weights along the run
        ("trained ours (results/smoke/ch5/runs/a/ours/seed0)", "mean w_obst per quadrant: front-left"),
    ),
}


def execute(name: str) -> tuple[str, int]:
    """Run notebooks/<name>.ipynb from the repository root; its printed text and its number of images."""
    import nbclient
    import nbformat

    nb = nbformat.read(REPO / "notebooks" / f"{name}.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")  # stored without outputs
    client = nbclient.NotebookClient(nb, timeout=600, resources={"metadata": {"path": str(REPO)}})
    client.execute()
    outputs = [o for c in nb.cells for o in c.get("outputs", [])]
    text = "".join(o.get("text", "") for o in outputs)
    text += "".join(o.get("data", {}).get("text/markdown", "") for o in outputs)
    images = sum("image/png" in o.get("data", {}) for o in outputs)
    return text, images


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(NOTEBOOKS))
def test_chapter_notebook_executes_on_the_smoke_artefacts(
    smoke_workdir: Path, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    targets, n_images, demo_lines = NOTEBOOKS[name]
    build_smoke(smoke_workdir, *targets)
    monkeypatch.setenv("REPRO_ROOT", str(smoke_workdir))
    monkeypatch.setenv("REPRO_BUDGET", "smoke")
    text, images = execute(name)
    assert "is missing" not in text and "no trained" not in text, text[-3000:]
    assert f"## Chapter {name[-1]}" in text  # the chapter's section of the reproduction report
    assert images == n_images, text[-3000:]  # inline figures, not swallowed by the Agg backend
    for line in demo_lines:
        assert line in text, text[-3000:]
