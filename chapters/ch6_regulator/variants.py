"""Run names for ablations: `method` or `method@key=value,key=value` (e.g. `sac_reg@regulator.lam=0.05`,
`sac_reg@noise=0.1`). The workflow expands a figure's variants into such names; `train` parses them."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from chapters.common.config import ConfigError, parse_overrides

DEFAULT = "default"
#: Variant keys that are not method-config overrides.
NOISE_KEY = "noise"


@dataclass(frozen=True)
class RunName:
    method: str
    overrides: list[str] = field(default_factory=list)
    noise: float = 0.0

    @property
    def variant(self) -> str:
        parts = [*self.overrides, *([f"{NOISE_KEY}={self.noise:g}"] if self.noise else [])]
        return ",".join(parts) if parts else DEFAULT


def run_name(method: str, variant: str = DEFAULT) -> str:
    """The run directory's method part for `method` with `variant` ('default' leaves it unchanged)."""
    return method if variant in (DEFAULT, "") else f"{method}@{variant}"


def parse_run_name(name: str) -> RunName:
    """Split a run name into method, config overrides and the noise level."""
    method, _, variant = name.partition("@")
    overrides, noise = [], 0.0
    for item in filter(None, variant.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise ConfigError(f"run '{name}': variant '{item}' must look like key=value")
        if key == NOISE_KEY:
            noise = float(value)
        else:
            overrides.append(item)
    return RunName(method, overrides, noise)


def check_variants(cfg: Any, figures: Mapping[str, Any]) -> None:
    """Resolve every figure's method x variant against the chapter config `cfg` (`Ch6Config`), so a
    misspelt override key fails when the workflow loads, naming the figure."""
    from chapters.ch6_regulator.config import resolve_method

    for fig, spec in figures.items():
        for method in spec.methods:
            for variant in spec.variants:
                run = parse_run_name(run_name(method, variant))
                try:
                    resolve_method(cfg, run.method, overrides=parse_overrides(run.overrides))
                except ConfigError as exc:
                    raise ConfigError(f"figure '{fig}', variant '{variant}': {exc}") from None
