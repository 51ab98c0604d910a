"""Validation of controller gains: one place for the one-line errors every controller raises."""

from __future__ import annotations

import numpy as np

from umsctl.exceptions import ParameterError


def positive_gain(name: str, value: float) -> float:
    """``value`` as a float; ParameterError naming the gain unless it is finite and > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"gain {name} must be a number, got {value!r}") from None
    if not np.isfinite(x) or x <= 0.0:
        raise ParameterError(f"gain {name} must be finite and > 0, got {value!r}")
    return x
