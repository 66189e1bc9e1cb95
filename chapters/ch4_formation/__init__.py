"""Chapter 4: safe multi-robot formation navigation behind distributed NMPC safety filters (Sec. 4.3-4.6).

* :class:`FormationFilter` (``safety_filter.py``): one NMPC filter per robot, Eq. (4.2), on the shared core
* :class:`DMPCController` (``dmpc.py``): the decentralised MPC baseline [112]
* :class:`MASAC` (``masac.py``): multi-agent SAC, CTDE; ``critic="attention"`` is ours / ATT (MAAC-style
  attention critic, Sec. 4.4.2), ``critic="mlp"`` the MASAC baseline; :class:`MADDPG` (``maddpg.py``)
* :class:`FilteredFormation` (``filtered.py``): the env behind the filters, with the MPC-deviation penalty

    from envs_src.formation import FormationEnv
    from chapters.ch4_formation import MASAC, FormationFilter, FilteredFormation
    env = FilteredFormation(FormationEnv(scenario="cylinders"), FormationFilter())
    agent = MASAC(n_agents=3, action_low=(0, -0.75), action_high=(1.0, 0.75), critic="attention")
"""

from chapters.ch4_formation.dmpc import DMPCConfig, DMPCController
from chapters.ch4_formation.filtered import FilteredFormation
from chapters.ch4_formation.maddpg import MADDPG, MADDPGConfig
from chapters.ch4_formation.masac import MASAC, MASACConfig
from chapters.ch4_formation.safety_filter import FilterConfig, FormationFilter

__all__ = [
    "MADDPG",
    "MASAC",
    "DMPCConfig",
    "DMPCController",
    "FilterConfig",
    "FilteredFormation",
    "FormationFilter",
    "MADDPGConfig",
    "MASACConfig",
]
