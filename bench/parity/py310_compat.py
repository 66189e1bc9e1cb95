"""Python 3.10 semantics that Safety-Gymnasium 1.0 relies on, for a reference venv on Python >= 3.11.

Safety-Gymnasium 1.0 targets Python <= 3.10: its navigation-task geometry dataclasses
(``safety_gymnasium/assets/geoms``, imported by the package's ``__init__``) use NumPy arrays as field
defaults.  Python 3.11 rejects every unhashable default ("mutable default ... is not allowed"); 3.10
rejected only list, dict and set.  `apply` restores the 3.10 rule in ``dataclasses`` for the current
process, so the package imports and behaves exactly as on 3.10.  It changes nothing of Safety-Gymnasium
or OmniSafe, and the velocity tasks do not use those dataclasses.  Standalone (stdlib only): the
reference workers import it before Safety-Gymnasium.
"""

from __future__ import annotations

import dataclasses
import inspect
import textwrap

_PY311_CHECK = "if f._field_type is _FIELD and f.default.__class__.__hash__ is None:"
_PY310_CHECK = "if f._field_type is _FIELD and isinstance(f.default, (list, dict, set)):"


def apply() -> bool:
    """Restore Python 3.10's mutable-default check; returns whether anything was changed (False on 3.10)."""
    src = inspect.getsource(dataclasses._get_field)  # type: ignore[attr-defined]
    if _PY311_CHECK not in src:
        if _PY310_CHECK in src:
            return False
        raise RuntimeError("unexpected dataclasses._get_field; cannot restore the Python 3.10 check")
    exec(textwrap.dedent(src.replace(_PY311_CHECK, _PY310_CHECK)), dataclasses.__dict__)
    return True
