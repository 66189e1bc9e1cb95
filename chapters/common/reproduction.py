r"""Entry point: assemble `reports/reproduction.md` from the chapters' own sections.

Each chapter writes a Markdown section (its numbers beside the thesis's and a verdict per claim, all read
from its artefacts); this module only lists every target of the contract with whether it is built and at
which budget (from its provenance file), and appends the sections. It knows no chapter.

    python -m chapters.common.reproduction --targets workflow/targets.yaml --budget quick \
        --sections results/quick/ch6/reproduction.md --out reports/reproduction.md
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from chapters.common.config import load_yaml
from chapters.common.evidence import shipped_section
from chapters.common.plotting import provenance_path
from chapters.common.provenance import git_info


@dataclass
class Claim:
    """One thesis claim, its verdict in our run ('holds', 'partly', 'does not hold', 'not built',
    'undetermined') and the numbers behind it."""

    target: str
    text: str
    verdict: str
    evidence: str

    def line(self) -> str:
        return f"- **{self.verdict}** ({self.target}) {self.text} — {self.evidence}"


def verdict_of(hits: int, total: int) -> str:
    """'holds' if every case agrees, 'partly' if most do, 'does not hold' otherwise; 'not built' if none."""
    if total == 0:
        return "not built"
    return "holds" if hits == total else ("partly" if hits > total / 2 else "does not hold")


def section_cli(
    build: Callable[[Path, Path, str], str], doc: str | None, argv: list[str] | None = None
) -> None:
    """A chapter's section entry point: `--results DIR --tables DIR --budget B --out FILE`."""
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--results", required=True, help="results/<budget>/<chapter>")
    p.add_argument("--tables", default="tables")
    p.add_argument("--budget", required=True)
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(build(Path(args.results), Path(args.tables), args.budget))


def target_rows(targets: dict[str, list[str]], root: Path) -> list[str]:
    """One Markdown row per target: chapter, path, built or not, the budget its provenance records."""
    rows = ["| chapter | target | built | budget |", "|---|---|---|---|"]
    for chapter, paths in targets.items():
        for rel in paths:
            path = root / rel
            budget = "—"
            prov = provenance_path(path)
            if prov.is_file():
                record = json.loads(prov.read_text())
                budget = str(record.get("budget") or record.get("config", {}).get("budget", "—"))
            rows.append(f"| {chapter} | `{rel}` | {'yes' if path.is_file() else 'no'} | {budget} |")
    return rows


def shipped_evidence(evidence: Path | None) -> list[str]:
    """The committed evidence of every chapter (`evidence/<chapter>/evidence_claims.md`), each with the
    commit that made its runs and the runs that another commit or a dirty tree made."""
    lines = ["## Shipped evidence (3 seeds, `budget=evidence`)", ""]
    found = sorted(evidence.glob("*/evidence_claims.md")) if evidence and evidence.is_dir() else []
    if not found:
        return [*lines, "None shipped yet: `snakemake evidence --config budget=evidence -c2`, then"
                " `python -m chapters.common.evidence export` (README, Evidence).", ""]  # fmt: skip
    for claims in found:
        lines += [*shipped_section(claims.parent), ""]
    return lines


def assemble(
    targets: dict[str, list[str]], sections: list[Path], budget: str, root: Path, evidence: Path | None = None
) -> str:
    commit = git_info().get("commit") or "unknown"
    lines = [
        "# Reproduction report",
        "",
        f"Budget `{budget}`, commit `{commit}`. Thesis values come from each chapter's `reference/` files;",
        "every number of ours is read from the workflow's artefacts. Verdicts below the `paper` budget",
        "describe shortened runs, not the thesis's experiments.",
        "",
        "## Targets",
        "",
        *target_rows(targets, root),
        "",
    ]
    covered = set()
    for section in sorted(sections, key=lambda p: p.parent.name):  # ch3, ch4, ... as the targets
        lines += [section.read_text().rstrip(), ""]
        covered.add(section.parent.name)
    for chapter in targets:
        if chapter not in covered:
            lines += [f"## {chapter}", "", "No section yet: its targets are not in the workflow.", ""]
    return "\n".join(lines + shipped_evidence(evidence))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--targets", required=True)
    p.add_argument("--budget", required=True)
    p.add_argument("--sections", nargs="*", default=[], help="results/<budget>/<chapter>/reproduction.md")
    p.add_argument("--root", default=".", help="where figures/ and tables/ live")
    p.add_argument("--evidence", default=None, help="the repository's evidence/ folder (shipped claims)")
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    targets = load_yaml(args.targets)
    evidence = Path(args.evidence) if args.evidence else None
    text = assemble(targets, [Path(s) for s in args.sections], args.budget, Path(args.root), evidence)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
