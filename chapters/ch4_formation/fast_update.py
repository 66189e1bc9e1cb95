"""A compiled variant of the chapter-4 MASAC / ATT update (issue 17), for `bench/gpu_check.py`.

`compile_networks(agent)` replaces, on the instance, the `forward` of the agent's actor, critic and
target critic by `torch.compile` versions of themselves: `agent.update()` (thesis Sec. 4.4.1-4.4.2:
critic regression, actor step, temperature step, Polyak targets) then runs the same mathematics with
fused kernels, while state dicts, `save` and `load` are unchanged (the modules themselves stay).
"""

from __future__ import annotations

from typing import Any

import torch

NETWORKS = ("actor", "critic", "critic_target")


def compile_networks(agent: Any, mode: str | None = None, backend: str = "inductor") -> list[str]:
    """Compile the forward passes of the agent's networks in place; returns the names compiled.

    `backend='aot_eager'` traces without generating kernels (a quick check that compilation works)."""
    done = []
    for name in NETWORKS:
        module = getattr(agent, name, None)
        if isinstance(module, torch.nn.Module) and "forward" not in module.__dict__:
            module.forward = torch.compile(module.forward, mode=mode, backend=backend)
            done.append(name)
    if not done:
        raise ValueError(f"compile_networks: the agent has none of {', '.join(NETWORKS)}")
    return done


def uncompile_networks(agent: Any) -> None:
    """Undo `compile_networks` (back to the modules' own `forward`)."""
    for name in NETWORKS:
        module = getattr(agent, name, None)
        if isinstance(module, torch.nn.Module):
            module.__dict__.pop("forward", None)


__all__ = ["compile_networks", "uncompile_networks"]
