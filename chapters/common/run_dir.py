"""Layout of one training run's directory, shared by every chapter.

<run>/config.json        resolved config (written at start)
<run>/train.partial.csv  the log while training runs
<run>/.lock              held by the one trainer working here (flock; its pid, emptied at the end)
<run>/segments.jsonl     code and host of every start / resume (while the run is incomplete)
<run>/ckpt/step_<n>/     the last two checkpoints: model, replay buffer, state.json (see run_session)
<run>/ckpt/bad-step_<n>/ a checkpoint set aside as unusable (kept until the run completes)
<run>/train.csv          final training log      } written only when the run completes,
<run>/model.zip          final model             } so an interrupted run never leaves
<run>/provenance.json    budget, seed, git, ...  } outputs that look finished; provenance.json
                                                   is written last: the run's completion marker
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class RunDir:
    """Paths inside one run directory."""

    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))

    @property
    def config(self) -> Path:
        return self.root / "config.json"

    @property
    def partial_log(self) -> Path:
        return self.root / "train.partial.csv"

    @property
    def log(self) -> Path:
        return self.root / "train.csv"

    @property
    def model(self) -> Path:
        return self.root / "model.zip"

    @property
    def provenance(self) -> Path:
        return self.root / "provenance.json"

    @property
    def ckpt(self) -> Path:
        return self.root / "ckpt"

    def latest_checkpoint(self) -> Path | None:
        """The newest complete checkpoint directory (`ckpt/step_<n>`), or None."""
        found = sorted(self.ckpt.glob("step_*")) if self.ckpt.is_dir() else []
        return found[-1] if found else None

    def make(self) -> RunDir:
        self.ckpt.mkdir(parents=True, exist_ok=True)
        return self
