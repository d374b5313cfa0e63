"""Linear forms: the one representation every part of the model builder speaks.

A signal (a derivative, a force, an output) is written as ``{name: coefficient}``, a linear
combination of states and inputs. Coefficients are floats or CasADi expressions; only +, -, *
and / are used on them, so one code path serves the numeric and the symbolic model. The parts
of a model (vehicle topology, suspension elements, weighting filters) contribute forms; the
builder only collects them and turns them into matrices at the end.

Examples
--------
>>> from regenopt.forms import combine, var
>>> combine((2.0, var("x")), (-1.0, {"x": 1.0, "w": 3.0}))
{'x': 1.0, 'w': -3.0}
"""

from __future__ import annotations

from typing import Any

__all__ = ["Form", "combine", "var", "is_zero_coefficient"]

Form = dict[str, Any]


def combine(*terms: tuple[Any, Form]) -> Form:
    """Σ coefficient · form, with the keys in first-seen order."""
    out: Form = {}
    for coef, form in terms:
        for key, value in form.items():
            out[key] = out[key] + coef * value if key in out else coef * value
    return out


def var(name: str) -> Form:
    """The form of one state or input."""
    return {name: 1.0}


def is_zero_coefficient(value: Any) -> bool:
    """True for a plain number equal to zero (a symbol is never taken as zero)."""
    return isinstance(value, (int, float)) and value == 0.0
