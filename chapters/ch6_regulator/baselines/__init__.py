"""Chapter-6 baselines (thesis Sec. 6.5.2), each a real implementation of its paper."""

from chapters.ch6_regulator.baselines.ppo_pid import PPOPID

__all__ = ["PPOPID"]
