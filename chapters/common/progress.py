"""A tqdm progress bar over env steps for SB3's `learn()` (resume-aware)."""

from __future__ import annotations

import sys

from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm


class ProgressBar(BaseCallback):
    """Shows steps done of the run's total, starting where a resumed run left off."""

    def __init__(self, total: int, desc: str = "train") -> None:
        super().__init__()
        self.total, self.desc = total, desc
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        interactive = sys.stderr.isatty()
        self.bar = tqdm(
            total=self.total,
            initial=self.model.num_timesteps,
            desc=self.desc,
            unit="step",
            mininterval=0.5 if interactive else 30.0,
            dynamic_ncols=True,
        )

    def _on_step(self) -> bool:
        assert self.bar is not None
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
