"""Layout of one training run's directory, shared by every chapter.

<run>/config.json        resolved config (written at start)
<run>/train.partial.csv  the log while training runs
<run>/ckpt/              last checkpoint: model, replay buffer, logger state
<run>/train.csv          final training log      } written only when the run completes,
<run>/model.zip          final model             } so an interrupted run never leaves
<run>/provenance.json    budget, seed, git, ...  } outputs that look finished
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

    @property
    def ckpt_model(self) -> Path:
        return self.ckpt / "model.zip"

    @property
    def ckpt_buffer(self) -> Path:
        return self.ckpt / "replay_buffer.pkl"

    @property
    def ckpt_state(self) -> Path:
        return self.ckpt / "state.json"

    def make(self) -> RunDir:
        self.ckpt.mkdir(parents=True, exist_ok=True)
        return self
