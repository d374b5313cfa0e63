"""Short, readable ``repr`` texts of result objects (key numbers with their units).

Units come from the index registry (:mod:`regenopt.indices`); an index the registry does not
know is shown without a unit.

Examples
--------
>>> quantity("power_electrical_W", 23.456)
'power_electrical_W=23.46 W'
>>> quantity("handling_rms", 0.31)
'handling_rms=0.31'
>>> quantity("efficiency", None)
'efficiency=None'
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

from .errors import RegenoptError
from .indices import unit_of

__all__ = ["quantity", "quantities", "KEY_INDICES"]

#: The indices a repr shows, in this order, when the object has them (base names).
KEY_INDICES: tuple[str, ...] = ("comfort_weighted_rms_m_s2", "heave_accel_rms_m_s2",
                                "handling_rms", "handling_rms_worst", "stroke_rms_m",
                                "power_mechanical_W", "power_electrical_W")


def _unit(name: str) -> str:
    try:
        unit = unit_of(name)
    except (RegenoptError, KeyError, ValueError):
        return ""
    return "" if unit in ("-", "") else unit


def quantity(name: str, value: Any, unit: str | None = None) -> str:
    """``name=value unit`` with 4 significant digits (``unit`` default: the registry's)."""
    if value is None:
        return f"{name}=None"
    try:
        text = f"{float(value):.4g}"
    except (TypeError, ValueError):
        return f"{name}={value!r}"
    unit = _unit(name) if unit is None else unit
    return f"{name}={text}" + (f" {unit}" if unit else "")


def quantities(values: Mapping[str, Any], names: Iterable[str] = KEY_INDICES) -> str:
    """Comma-separated :func:`quantity` of each of ``names`` present (and not None)."""
    return ", ".join(quantity(n, values[n]) for n in names if values.get(n) is not None)
