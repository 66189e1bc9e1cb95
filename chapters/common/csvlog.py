"""Append-only CSV training log with a fixed header, truncatable on resume."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any


class CSVLog:
    """Rows of scalars keyed by env step; the header is fixed by the first row written.

    Keys missing from a later row are written empty; a new key after the header is fixed is an error,
    because silently dropping a logged quantity hides bugs.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.fields: list[str] | None = None
        if self.path.exists() and self.path.stat().st_size > 0:
            with self.path.open(newline="") as fh:
                self.fields = next(csv.reader(fh), None)

    def write(self, row: dict[str, Any]) -> None:
        """Append `row`; a header first whenever the file is new or was removed (a run started afresh)."""
        if self.fields is None or not self.path.is_file() or self.path.stat().st_size == 0:
            self.fields = list(row)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with self.path.open("w", newline="") as fh:
                csv.writer(fh).writerow(self.fields)
        extra = set(row) - set(self.fields)
        if extra:
            raise KeyError(f"{self.path}: keys {sorted(extra)} not in header {self.fields}")
        with self.path.open("a", newline="") as fh:
            csv.writer(fh).writerow([_fmt(row.get(k)) for k in self.fields])

    def truncate_after(self, step: int, step_key: str = "step") -> None:
        """Drop rows logged after `step` (used when resuming from an earlier checkpoint)."""
        if not self.path.exists():
            return
        with self.path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        if not rows:
            return
        kept = [r for r in rows if int(float(r[step_key])) <= step]
        with self.path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=self.fields or list(rows[0]))
            writer.writeheader()
            writer.writerows(kept)


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return str(value)
