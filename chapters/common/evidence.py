r"""Entry points for the evidence tier (issue 19): assemble `reports/evidence.md`, and copy a finished
build's compact outputs into the repository's `evidence/<chapter>/` (what is committed and shipped).

    python -m chapters.common.evidence report --budget evidence --out reports/evidence.md \
        --sections results/evidence/ch6/evidence_claims.md ...
    python -m chapters.common.evidence export --results results/evidence --dest evidence [--chapters ch6]
    python -m chapters.common.evidence export --merge ...   # a part of a chapter's set, beside earlier parts

`export` keeps per-run logs, evaluations, configs and provenance, never models, replay buffers or
checkpoints, and writes `evidence/<chapter>/manifest.json`: per run the commit that made it, and the
evidence's stated commit (the newest run's), with every run made by another commit (or from a dirty tree)
flagged, and per older commit the source files changed between it and the stated one (so a reader sees
whether the code that trained changed). Without `--merge` a chapter's shipped runs are replaced; with it
they are kept beside the new part, and the chapter's aggregated CSV and claim table (now stale) are removed
until they are rebuilt from the merged runs (evidence/README.md). It knows no chapter: a chapter is a
folder of `results/<budget>/`.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

from chapters.common.provenance import git_info, write_json_atomic

#: per-run files that are compact and say what the run did (CSV logs, evaluations, configs, provenance)
RUN_FILES = ("train.csv", "provenance.json", "config.json", "segments.jsonl", "eval.json", "eval.csv")
RUN_SUFFIXES = (".csv", ".json", ".jsonl")
SKIP_PARTS = ("ckpt", "checkpoints", "replay", "buffer")  # never shipped (large, binary)
MAX_FILE_BYTES = 5_000_000
#: what can change what a run does; an older run's changes are listed for these paths only
SOURCE_PATHS = ("chapters", "envs_src", "workflow", "pyproject.toml", "constraints")
REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "evidence"  # the repository's committed evidence/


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
    for commit, files in (manifest.get("changed_since") or {}).items():
        if files is None:
            change = "unknown (git could not compare them)"
        elif files:
            change = ", ".join(f"`{f}`" for f in files)
        else:
            change = "none"
        note += f"; source files changed from `{commit[:7]}` to the stated commit: {change}"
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


def _aggregated(chapter_dir: Path) -> list[Path]:
    """A chapter's aggregated evidence CSV, its provenance and the claim tables (not its figures' CSVs)."""
    return [
        f
        for f in sorted(chapter_dir.glob("*"))
        if (f.name.startswith("evidence") and _shippable(f)) or f.name == "evidence_claims.md"
    ]


def _run_record(run: Path) -> dict[str, Any]:
    prov = json.loads((run / "provenance.json").read_text())
    git = prov.get("git") or {}
    return {
        "commit": git.get("commit"),
        "dirty": git.get("dirty"),
        "created": prov.get("created_utc") or prov.get("created") or prov.get("time"),
    }


def export_chapter(chapter_dir: Path, dest: Path, merge: bool = False) -> dict[str, Any]:
    """Copy one chapter's compact outputs (runs, aggregated CSVs, claim tables) into `dest`; returns the
    manifest written beside them. `merge` keeps the runs already in `dest` (a set built in parts; a run in
    both is replaced by the new one) and removes the stale aggregated files instead of copying the part's."""
    if not chapter_dir.is_dir():
        raise FileNotFoundError(f"no build at {chapter_dir} (valid: a results/<budget>/<chapter> folder)")
    if not merge and (dest / "runs").is_dir():
        shutil.rmtree(dest / "runs")  # a full build replaces what was shipped
    for run in _run_dirs(chapter_dir):
        rel = run.relative_to(chapter_dir)
        if (dest / rel).is_dir():
            shutil.rmtree(dest / rel)
        for f in sorted(run.iterdir()):
            if f.name in RUN_FILES or _shippable(f):
                (dest / rel).mkdir(parents=True, exist_ok=True)
                shutil.copy2(f, dest / rel / f.name)
    dest.mkdir(parents=True, exist_ok=True)
    if merge:  # the part's own tables cover only its runs; the chapter's must be rebuilt from all of them
        for f in _aggregated(dest):
            f.unlink()
    else:
        for f in _aggregated(chapter_dir):
            shutil.copy2(f, dest / f.name)
    runs = {str(run.relative_to(dest)): _run_record(run) for run in _run_dirs(dest)}
    manifest = manifest_of(runs, REPO)
    write_json_atomic(dest / "manifest.json", manifest)
    return manifest


def changed_files(old: str, new: str, repo: Path) -> list[str] | None:
    """Source files (`SOURCE_PATHS`) that differ between two commits; None where git cannot tell."""
    try:
        out = subprocess.run(
            ["git", "-C", str(repo), "diff", "--name-only", old, new, "--", *SOURCE_PATHS],
            capture_output=True, text=True, check=True, timeout=60,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.split()


def manifest_of(runs: dict[str, dict[str, Any]], repo: Path | None = None) -> dict[str, Any]:
    """The evidence's stated commit (the newest run's by creation time; without times, the one most runs
    were made by), the runs made by another commit or from a dirty tree, which the report flags, and (with
    `repo`) per other commit the source files changed between it and the stated one."""
    dated = [r for r in runs.values() if r.get("commit") and r.get("created")]
    commits = [r["commit"] for r in runs.values() if r.get("commit")]
    if dated:
        stated = max(dated, key=lambda r: r["created"])["commit"]
    else:
        stated = max(set(commits), key=commits.count) if commits else None
    flagged = sorted(
        name for name, r in runs.items() if r.get("commit") != stated or r.get("dirty") is not False
    )
    manifest: dict[str, Any] = {"commit": stated, "runs": runs, "flagged": flagged}
    if repo is not None and stated:
        others = sorted({c for c in commits if c != stated})
        manifest["changed_since"] = {c: changed_files(c, stated, repo) for c in others}
    return manifest


def export(
    results: Path, dest: Path, chapters: list[str] | None, merge: bool = False
) -> dict[str, dict[str, Any]]:
    """Export every chapter folder of `results` (or those named) into `dest/<chapter>/`."""
    names = chapters or sorted(p.name for p in results.iterdir() if p.is_dir() and (p / "runs").is_dir())
    if not names:
        raise FileNotFoundError(f"no chapter with runs under {results}")
    return {name: export_chapter(results / name, dest / name, merge) for name in names}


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
    exp.add_argument(
        "--merge", action="store_true", help="keep the runs already shipped (a chapter's set built in parts)"
    )
    args = p.parse_args(argv)
    if args.cmd == "report":
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(assemble([Path(s) for s in args.sections], args.budget))
        return
    for name, manifest in export(Path(args.results), Path(args.dest), args.chapters, args.merge).items():
        flagged = len(manifest["flagged"])
        print(
            f"{name}: {len(manifest['runs'])} runs -> {Path(args.dest) / name} (commit"
            f" {manifest['commit']}; {flagged} flagged: other commit or dirty tree)"
        )
        if args.merge:
            print(f"{name}: rebuild its claim table from the merged runs (evidence/README.md, in parts)")


if __name__ == "__main__":
    main()
