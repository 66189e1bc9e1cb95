"""Chapter 6: the learned action regulator (SAC-Reg, TD3-Reg) on SB3's SAC and TD3 (thesis Sec. 6.4)."""

from chapters.ch6_regulator.regulator import Regulator, regulator_loss
from chapters.ch6_regulator.sac_reg import SACReg
from chapters.ch6_regulator.td3_reg import TD3Reg
from chapters.common.cost_buffer import CostReplayBuffer

__all__ = ["CostReplayBuffer", "Regulator", "SACReg", "TD3Reg", "regulator_loss"]
