"""`snakemake evidence` end to end at budget=smoke (after the chapters' smoke builds, whose runs it reuses):
every chapter's claim table and the evidence report, then the export into an `evidence/` folder."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from conftest import build_smoke

from chapters.common.evidence import export

VERDICTS = {"holds", "does not hold", "not resolved at this budget"}


@pytest.mark.slow
def test_evidence_pipeline_builds_and_exports_at_smoke(smoke_workdir: Path, tmp_path: Path) -> None:
    build_smoke(smoke_workdir, "evidence")
    report = (smoke_workdir / "reports" / "evidence.md").read_text()
    for chapter in ("ch3", "ch4", "ch5", "ch6"):
        assert f"## {chapter}" in report
        table = pd.read_csv(smoke_workdir / "results" / "smoke" / chapter / "evidence_claims.csv")
        assert len(table) > 0 and set(table["verdict"]) <= VERDICTS, chapter
        # smoke has one seed: nothing may hold or fail on it, except a count that is already nonzero
        # (chapter 6's table has one row per task and pair, no claim column)
        judged = table[table["claim"] != "filtered training never collides"] if "claim" in table else table
        assert set(judged["verdict"]) == {"not resolved at this budget"}, chapter
    manifests = export(smoke_workdir / "results" / "smoke", tmp_path / "evidence", None)
    assert set(manifests) >= {"ch3", "ch4", "ch5", "ch6"}
    shipped = tmp_path / "evidence" / "ch6"
    assert (shipped / "evidence_claims.md").is_file() and (shipped / "manifest.json").is_file()
    assert not list(shipped.rglob("*.zip")) and not list(shipped.rglob("*.pt"))
    assert json.loads((shipped / "manifest.json").read_text())["runs"]
