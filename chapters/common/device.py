"""Device selection: `auto` takes the GPU when one is present."""

from __future__ import annotations

import torch


def resolve_device(device: str = "auto") -> torch.device:
    """Map 'auto' | 'cpu' | 'cuda[:i]' | 'mps' to a torch device; 'auto' prefers CUDA, then CPU."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def limit_cpu_threads(threads: int) -> None:
    """Pin torch's intra-op threads so parallel workflow jobs do not oversubscribe the cores."""
    if threads > 0:
        torch.set_num_threads(threads)
