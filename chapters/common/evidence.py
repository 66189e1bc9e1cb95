"""Entry points for the evidence tier (issue 19): assemble `reports/evidence.md`, and copy a finished
build's compact outputs into the repository's `evidence/<chapter>/` (what is committed and shipped).

    python -m chapters.common.evidence report --budget evidence --out reports/evidence.md \
        --sections results/evidence/ch6/evidence_claims.md ...
    python -m chapters.common.evidence export --results results/evidence --dest evidence [--chapters ch6]

`export` keeps per-run logs, evaluations, configs and provenance, never models, replay buffers or
checkpoints, and writes `evidence/<chapter>/manifest.json`: per run the commit that made it, and the
evidence's stated commit (the newest run's), with every run made by another commit (or from a dirty tree)
flagged. It knows no chapter: a chapter is a folder of `results/<budget>/`.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from typing import Any

from chapters.common.provenance import git_info, write_json_atomic

#: per-run files that are compact and say what the run did (CSV logs, evaluations, configs, provenance)
RUN_FILES = ("train.csv", "provenance.json", "config.json", "segments.jsonl", "eval.json", "eval.csv")
RUN_SUFFIXES = (".csv", ".json", ".jsonl")
SKIP_PARTS = ("ckpt", "checkpoints", "replay", "buffer")  # never shipped (large, binary)
MAX_FILE_BYTES = 5_000_000
SHIPPED = Path(__file__).resolve().parents[2] / "evidence"  # the repository's committed evidence/


def shipped_section(chapter_dir: Path) -> list[str]:
    """One chapter's committed evidence (`evidence/<chapter>/`): the commit that made its runs, the runs
    made by another commit or a dirty tree, and its claim table; a line saying so where none is shipped."""
    claims = chapter_dir / "evidence_claims.md"
    if not claims.is_file():
        return [
            f"No evidence shipped for `{chapter_dir.name}` yet: `snakemake evidence --config budget=evidence"
            " -c2`, then `python -m chapters.common.evidence export` (README, Evidence)."
        ]
    manifest_path = chapter_dir / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {}
    flagged = manifest.get("flagged") or []
    note = f"`{chapter_dir.name}`: runs made at commit `{manifest.get('commit') or 'unknown'}`"
    if flagged:
        runs = ", ".join(f"`{r}`" for r in flagged)
        note += f"; **{len(flagged)} run(s) made by another commit or a dirty tree**: {runs}"
    return [f"{note}.", "", claims.read_text().rstrip()]


def assemble(sections: list[Path], budget: str) -> str:
    """`reports/evidence.md`: one claim table per chapter that has evidence runs, in chapter order."""
    commit = git_info().get("commit") or "unknown"
    lines = [
        "# Evidence report",
        "",
        f"Budget `{budget}`, built at commit `{commit}`. Every verdict is judged over seeds with a 95 %"
        " bootstrap interval (`chapters/common/intervals.py`): 'holds' / 'does not hold' only when the",
        "interval excludes the other side, 'not resolved at this budget' otherwise or below 3 seeds.",
        "",
    ]
    for section in sorted(sections, key=lambda p: p.parent.name):
        lines += [f"## {section.parent.name}", "", section.read_text().rstrip(), ""]
    return "\n".join(lines)


def _run_dirs(chapter_dir: Path) -> list[Path]:
    return sorted(p.parent for p in chapter_dir.glob("runs/**/provenance.json"))


def _shippable(path: Path) -> bool:
    return (
        path.is_file()
        and path.suffix in RUN_SUFFIXES
        and not any(part in SKIP_PARTS for part in path.parts)
        and path.stat().st_size <= MAX_FILE_BYTES
    )


def export_chapter(chapter_dir: Path, dest: Path) -> dict[str, Any]:
    """Copy one chapter's compact outputs (runs, aggregated CSVs, claim tables) into `dest`; returns the
    manifest written beside them."""
    if not chapter_dir.is_dir():
        raise FileNotFoundError(f"no build at {chapter_dir} (valid: a results/<budget>/<chapter> folder)")
    runs: dict[str, dict[str, Any]] = {}
    for run in _run_dirs(chapter_dir):
        rel = run.relative_to(chapter_dir)
        for f in sorted(run.iterdir()):
            if f.name in RUN_FILES or _shippable(f):
                (dest / rel).mkdir(parents=True, exist_ok=True)
                shutil.copy2(f, dest / rel / f.name)
        prov = json.loads((run / "provenance.json").read_text())
        git = prov.get("git") or {}
        runs[str(rel)] = {
            "commit": git.get("commit"),
            "dirty": git.get("dirty"),
            "created": prov.get("created") or prov.get("time"),
        }
    for f in sorted(chapter_dir.glob("*")):  # aggregated CSVs and the claim tables
        if (f.name.startswith("evidence") and _shippable(f)) or f.name == "evidence_claims.md":
            dest.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dest / f.name)
    manifest = manifest_of(runs)
    dest.mkdir(parents=True, exist_ok=True)
    write_json_atomic(dest / "manifest.json", manifest)
    return manifest


def manifest_of(runs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The evidence's commit (the one most runs were made by; ties: the newest run's) and the runs
    made by another commit or from a dirty tree, which the report flags."""
    commits = [r["commit"] for r in runs.values() if r.get("commit")]
    stated = max(set(commits), key=commits.count) if commits else None
    flagged = sorted(
        name for name, r in runs.items() if r.get("commit") != stated or r.get("dirty") is not False
    )
    return {"commit": stated, "runs": runs, "flagged": flagged}


def export(results: Path, dest: Path, chapters: list[str] | None) -> dict[str, dict[str, Any]]:
    """Export every chapter folder of `results` (or those named) into `dest/<chapter>/`."""
    names = chapters or sorted(p.name for p in results.iterdir() if p.is_dir() and (p / "runs").is_dir())
    if not names:
        raise FileNotFoundError(f"no chapter with runs under {results}")
    return {name: export_chapter(results / name, dest / name) for name in names}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    rep = sub.add_parser("report", help="assemble reports/evidence.md from the chapters' claim tables")
    rep.add_argument("--budget", required=True)
    rep.add_argument("--sections", nargs="*", default=[])
    rep.add_argument("--out", required=True)
    exp = sub.add_parser("export", help="copy a finished build's compact outputs into evidence/")
    exp.add_argument("--results", default="results/evidence", help="results/<budget> of the build")
    exp.add_argument("--dest", default="evidence")
    exp.add_argument("--chapters", nargs="*", default=None)
    args = p.parse_args(argv)
    if args.cmd == "report":
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(assemble([Path(s) for s in args.sections], args.budget))
        return
    for name, manifest in export(Path(args.results), Path(args.dest), args.chapters).items():
        flagged = len(manifest["flagged"])
        print(
            f"{name}: {len(manifest['runs'])} runs -> {Path(args.dest) / name} (commit"
            f" {manifest['commit']}; {flagged} flagged: other commit or dirty tree)"
        )


if __name__ == "__main__":
    main()
