"""Named string options of the chapter-6 baselines and the one check that rejects a value that cannot
take effect (naming the key and the valid values)."""

from __future__ import annotations

from typing import Any


def check_option(key: str, value: Any, valid: tuple[str, ...]) -> None:
    """A value that cannot take effect is an error naming the key and the valid values."""
    if value not in valid:
        raise ValueError(f"{key}={value!r} is not valid; choose one of: {', '.join(valid)}")
