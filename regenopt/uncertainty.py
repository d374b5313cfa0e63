"""Uncertain parameters and robust statistics, shared by ``regenopt sweep`` and the design
problems of ``regenopt pareto``.

One reader of an ``[*.uncertain.NAME]`` table (:func:`parse_uncertain`: ``normal``,
``uniform`` or ``scenarios``, a road class mix for ``road``), one parser of robust output names
(:func:`robust_output`: ``INDEX_mean``, ``INDEX_std``, ``INDEX_qNN``, ``INDEX_worst``), one rule
for the sense of ``_worst`` (:func:`worst_is_maximum`, from the index registry) and the value
rules of the model parameters (:func:`parameter_unit`, :func:`check_values`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import ParameterError
from .indices import index_spec
from .params import _HALF_CAR_RULES, _TRANSDUCER_RULES, _VEHICLE_RULES, check_number
from .road import ISO8608_CLASSES

__all__ = ["ROBUST_STATISTICS", "PROBLEM_STATISTICS", "MAX_SCENARIOS", "Uncertain", "RobustIndex",
           "DISTRIBUTION_KEYS", "Scenario", "parse_uncertain", "robust_output", "split_robust",
           "refuse_quantile",
           "scenario_set", "robust_value", "worst_is_maximum", "uncertain_parameter_names",
           "parameter_unit", "check_values", "to_model", "model_name"]

#: Robust statistics over the uncertainty samples, as name suffixes (``power_electrical_W_mean``);
#: the quantile's suffix carries its level (``_q90`` for 0.9).
ROBUST_STATISTICS = ("mean", "std", "quantile", "worst")


def _rule(local: str) -> tuple[str, str, str]:
    """(unit, description, rule) of a model parameter, from the tables of regenopt.params."""
    if local == "lead":
        return ("m", "ball-screw lead (M = 2 pi/lead)", "positive")
    if local == "c":
        return ("N s/m", "damping coefficient", "nonnegative")
    if local == "x":
        return ("m", "body point ahead of the CG", "any")
    for rules in (_VEHICLE_RULES, _HALF_CAR_RULES, _TRANSDUCER_RULES):
        if local in rules:
            return rules[local]
    return ("-", local, "any")


def parameter_unit(name: str) -> str:
    """SI unit of a design parameter (flat name, ``front.R_e`` or ``lead``)."""
    return _rule(name.rsplit(".", 1)[-1])[0]


def _model_name(name: str) -> str:
    """The model's parameter of a design name: ``lead`` -> ``M`` (M = 2 pi/lead)."""
    return name[: -len("lead")] + "M" if name.rsplit(".", 1)[-1] == "lead" else name


def to_model(name: str, values: Any) -> Any:
    """Values of the model parameter :func:`_model_name` of ``name`` (2 pi/lead for a lead)."""
    if name.rsplit(".", 1)[-1] == "lead":
        return 2.0 * math.pi / np.asarray(values, dtype=float)
    return values


def _check_values(label: str, name: str, values: np.ndarray) -> None:
    unit, description, rule = _rule(name.rsplit(".", 1)[-1])
    bad = ~np.isfinite(values)
    if rule == "positive":
        bad |= ~(values > 0)
        need = "> 0"
    elif rule == "nonnegative":
        bad |= ~(values >= 0)
        need = ">= 0"
    else:
        need = "finite"
    if bad.any():
        raise ParameterError(f"{label}: {name} ({description}) must be {need} [{unit}]; got "
                             f"{float(values[np.flatnonzero(bad)[0]])!r}")


@dataclass(frozen=True)
class Uncertain:
    """An uncertain parameter: ``normal`` (mean, std), ``uniform`` (lower, upper) or
    ``scenarios`` (values with weights). ``name`` is a model parameter, or ``road`` (scenarios
    of ISO 8608 classes)."""

    name: str
    distribution: str
    a: float = 0.0
    b: float = 0.0
    values: tuple[Any, ...] = ()
    weights: tuple[float, ...] = ()

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n values (road: indices into :attr:`values`)."""
        if self.distribution == "normal":
            return self.a + self.b * rng.standard_normal(n)
        if self.distribution == "uniform":
            return rng.uniform(self.a, self.b, n)
        k = rng.choice(len(self.values), size=n, p=np.asarray(self.weights))
        if self.name == "road":
            return k
        return np.asarray(self.values, dtype=float)[k]

    def describe(self) -> dict[str, Any]:
        if self.distribution == "normal":
            return {"name": self.name, "distribution": "normal", "mean": self.a, "std": self.b}
        if self.distribution == "uniform":
            return {"name": self.name, "distribution": "uniform", "lower": self.a,
                    "upper": self.b}
        return {"name": self.name, "distribution": "scenarios", "values": list(self.values),
                "weights": list(self.weights)}


@dataclass(frozen=True)
class RobustIndex:
    """An output of the sweep by name: an index (``stroke_rms_m``) or a robust statistic of one
    (``stroke_rms_m_worst``, ``power_electrical_W_mean``, ``..._std``, ``..._q90``)."""

    name: str
    index: str
    statistic: str | None = None


def _only(where: str, table: Mapping[str, Any], allowed: Sequence[str], what: str) -> None:
    for k in table:
        if k not in allowed:
            raise ParameterError(f"{where}: unknown key {k!r} in {what}; allowed: "
                                 f"{', '.join(allowed)}")


def _known_parameter(where: str, name: Any, allowed: Sequence[str], what: str) -> None:
    if not isinstance(name, str) or name not in allowed:
        raise ParameterError(f"{where}: unknown {what} {name!r}; allowed: {', '.join(allowed)}")


#: The keys of an uncertain parameter's table, by distribution (docs/formats.md lists them).
DISTRIBUTION_KEYS = {"normal": ("distribution", "mean", "std", "relative_std"),
                     "uniform": ("distribution", "lower", "upper", "relative"),
                     "scenarios": ("distribution", "values", "weights")}


def parse_uncertain(where: str, name: str, table: Any, nominal: Any, *, table_name: str = "sweep"
                    ) -> Uncertain:
    """An :class:`Uncertain` from its ``[TABLE.uncertain.NAME]`` table (``nominal``: the
    parameter's nominal value, for ``relative`` and a default ``mean``)."""
    label = f"{where}: uncertain parameter {name!r}"
    if not isinstance(table, Mapping):
        raise ParameterError(f"{label} must be a table with distribution = 'normal', "
                             f"'uniform' or 'scenarios'; got {table!r}")
    dist = table.get("distribution")
    allowed = DISTRIBUTION_KEYS
    if dist not in allowed:
        raise ParameterError(f"{label}: distribution must be 'normal', 'uniform' or "
                             f"'scenarios'; got {dist!r}")
    _only(where, table, allowed[dist], f"[{table_name}.uncertain.{name}]")
    if name == "road" and dist != "scenarios":
        raise ParameterError(f"{label}: the road takes distribution = 'scenarios' (values = "
                             "ISO 8608 classes, weights)")
    unit = "-" if name == "road" else parameter_unit(name)
    if dist == "scenarios":
        values = table.get("values")
        if not isinstance(values, list) or not values:
            raise ParameterError(f"{label}: values must be a non-empty list; got {values!r}")
        if name == "road":
            keys = [str(v).strip().upper() for v in values]
            bad = [v for v, k in zip(values, keys) if k not in ISO8608_CLASSES]
            if bad:
                raise ParameterError(f"{label}: {bad[0]!r} is not an ISO 8608 class A-H")
            values = keys
        else:
            values = [check_number(f"uncertain {name!r} value", v, unit=unit) for v in values]
            _check_values(label, name, np.array(values))
        weights = table.get("weights", [1.0] * len(values))
        if not isinstance(weights, list) or len(weights) != len(values):
            raise ParameterError(f"{label}: weights must be a list of {len(values)} numbers "
                                 f"(one per value); got {weights!r}")
        w = np.array([check_number(f"uncertain {name!r} weight", x, unit="-", nonnegative=True)
                      for x in weights])
        if not w.sum() > 0:
            raise ParameterError(f"{label}: the weights must not all be zero")
        return Uncertain(name, "scenarios", values=tuple(values),
                         weights=tuple((w / w.sum()).tolist()))
    if dist == "normal":
        mean = check_number(f"uncertain {name!r} mean", table.get("mean", nominal), unit=unit)
        if ("std" in table) == ("relative_std" in table):
            raise ParameterError(f"{label}: give one of std [{unit}] or relative_std (a "
                                 "fraction of the mean)")
        std = (check_number(f"uncertain {name!r} std", table["std"], unit=unit,
                            nonnegative=True) if "std" in table else
               abs(mean) * check_number(f"uncertain {name!r} relative_std",
                                        table["relative_std"], unit="-", nonnegative=True))
        return Uncertain(name, "normal", a=mean, b=std)
    if "relative" in table:
        if "lower" in table or "upper" in table:
            raise ParameterError(f"{label}: give lower and upper, or relative; not both")
        rel = check_number(f"uncertain {name!r} relative", table["relative"], unit="-",
                           nonnegative=True)
        lo, hi = nominal * (1 - rel), nominal * (1 + rel)
    else:
        if "lower" not in table or "upper" not in table:
            raise ParameterError(f"{label}: give lower and upper [{unit}], or relative (a "
                                 "fraction: nominal x (1 +- relative))")
        lo = check_number(f"uncertain {name!r} lower", table["lower"], unit=unit)
        hi = check_number(f"uncertain {name!r} upper", table["upper"], unit=unit)
    if not lo < hi:
        raise ParameterError(f"{label}: empty range: lower {lo!r} must be < upper {hi!r} "
                             f"[{unit}]")
    _check_values(label, name, np.array([lo, hi]))
    return Uncertain(name, "uniform", a=lo, b=hi)


def robust_output(where: str, name: Any, indices: Sequence[str], robust: bool, suffix: str,
                  what: str, *, table_name: str = "sweep",
                  statistics: Sequence[str] = ROBUST_STATISTICS) -> RobustIndex:
    """An index or a robust statistic of one, by name (``suffix``: the quantile's, ``q90``).

    ``statistics`` are the statistics the caller accepts (a problem: no quantile);
    ``table_name`` is the file's table (``sweep`` or ``problem``) in the messages."""
    if isinstance(name, str):
        if name in indices:
            return RobustIndex(name, name)
        for stat in statistics:
            tail = "_" + (suffix if stat == "quantile" else stat)
            if name.endswith(tail) and name[: -len(tail)] in indices:
                if not robust:
                    raise ParameterError(f"{where}: {what} {name!r} is a robust index: it "
                                         f"needs [{table_name}.uncertain] parameters")
                return RobustIndex(name, name[: -len(tail)], stat)
    tails = ", ".join("_" + (suffix if s == "quantile" else s) for s in statistics)
    extra = f" (robust: an index with {tails})" if robust else ""
    raise ParameterError(f"{where}: {what} {name!r} is not an index of this {table_name}; "
                         f"allowed: {', '.join(indices)}{extra}")


def worst_is_maximum(index: str, *, multi_corner: bool = False) -> bool:
    """Whether ``INDEX_worst`` is the maximum over the uncertainty (True) or the minimum (an
    index the registry maximises, such as the power)."""
    return index_spec(index, multi_corner=multi_corner).sense != "max"


#: Public names of the value rules (the sweep keeps its private spellings).
check_values = _check_values
model_name = _model_name


def uncertain_parameter_names(structure: Any) -> list[str]:
    """The model parameters of ``structure`` that may be design axes or uncertain (all but the
    condition's ``q``, ``speed`` and ``omega0``), with ``lead`` for every ``M``."""
    names = [n for n in structure.parameter_names() if n not in ("q", "speed", "omega0")]
    return names + [n[:-1] + "lead" for n in names if n.rsplit(".", 1)[-1] == "M"]


# ---- robust design problems (regenopt pareto) ---------------------------------------------

#: The statistics a design problem may name: smooth functions of the scenario copies. A
#: quantile is piecewise (its scenario changes with the design) and is refused.
PROBLEM_STATISTICS = ("mean", "std", "worst")

#: Most scenario copies a problem may hold (each is one covariance block of the NLP).
MAX_SCENARIOS = 64


def split_robust(name: str) -> tuple[str, str | None]:
    """``(index, statistic)`` of a problem's objective or constraint name, from the registry:
    ``("stroke_rms_m", "worst")`` for ``stroke_rms_m_worst``, ``("stroke_rms_m", "quantile")``
    for ``stroke_rms_m_q90``, ``(name, None)`` for a plain index (``handling_rms_worst`` is the
    half car's own index, not a statistic).

    Raises
    ------
    ParameterError
        For a name that is neither an index nor a statistic of one (the registry's message).

    Examples
    --------
    >>> split_robust("stroke_rms_m_worst"), split_robust("power_electrical_W_q90")
    (('stroke_rms_m', 'worst'), ('power_electrical_W', 'quantile'))
    """
    import re

    def known(index: str) -> bool:
        try:
            index_spec(index)
            return True
        except ParameterError:
            return False

    if known(name):
        return name, None
    for stat in PROBLEM_STATISTICS:
        base = name[: -len(stat) - 1]
        if name.endswith("_" + stat) and base and known(base):
            return base, stat
    m = re.fullmatch(r"(.+)_q\d+(p\d+)?", name)
    if m and known(m.group(1)):
        return m.group(1), "quantile"
    index_spec(name)  # raises the registry's message
    raise AssertionError  # pragma: no cover (index_spec raised)


def refuse_quantile(name: str, what: str) -> None:
    """The one line refusing a quantile in a design problem."""
    raise ParameterError(
        f"{what} {name!r}: a quantile is not a smooth function of the design (the scenario it "
        "picks changes with the design), so a problem cannot optimise or limit it; allowed "
        "suffixes: " + ", ".join("_" + s for s in PROBLEM_STATISTICS))


@dataclass(frozen=True)
class Scenario:
    """One scenario of a robust problem: parameter values and a weight.

    Attributes
    ----------
    label : str
        ``scenario1``, ``scenario2``, ... (the prefix of its indices in result files).
    values : dict
        Uncertain parameter -> value [SI unit of the parameter] (``road``: an ISO 8608 class).
    weight : float
        Probability weight (the weights of a problem sum to 1).
    """

    label: str
    values: Mapping[str, Any]
    weight: float

    def describe(self) -> dict[str, Any]:
        return {"label": self.label, "values": dict(self.values), "weight": self.weight}


def scenario_set(uncertain: Sequence[Uncertain], samples: int, seed: int
                 ) -> tuple[Scenario, ...]:
    """The scenarios of a robust problem.

    Every ``scenarios`` parameter gives its values exactly, with their weights (several such
    parameters: every combination, weights multiplied); the ``normal`` and ``uniform``
    parameters are drawn jointly, ``samples`` draws from ``numpy.random.default_rng(seed)``
    (in the order of ``uncertain``, as :meth:`Uncertain.draw`), each of weight 1/samples,
    combined with every combination of the scenario lists.

    Examples
    --------
    >>> k1 = Uncertain("k1", "scenarios", values=(1.6e5, 2.0e5), weights=(0.5, 0.5))
    >>> m2 = Uncertain("m2", "scenarios", values=(360.0, 460.0), weights=(0.75, 0.25))
    >>> [(s.label, s.values["k1"], s.values["m2"], s.weight)
    ...  for s in scenario_set((k1, m2), samples=8, seed=0)][:2]
    [('scenario1', 160000.0, 360.0, 0.375), ('scenario2', 160000.0, 460.0, 0.125)]
    """
    import itertools

    lists = [u for u in uncertain if u.distribution == "scenarios"]
    drawn = [u for u in uncertain if u.distribution != "scenarios"]
    rng = np.random.default_rng(seed)
    draws = {u.name: u.draw(rng, samples) for u in drawn}
    n_draw = samples if drawn else 1
    out = []
    for combo in itertools.product(*(range(len(u.values)) for u in lists)):
        w_list = float(np.prod([u.weights[k] for u, k in zip(lists, combo)]))
        for j in range(n_draw):
            values: dict[str, Any] = {u.name: u.values[k] for u, k in zip(lists, combo)}
            values.update({u.name: float(draws[u.name][j]) for u in drawn})
            out.append((values, w_list / n_draw))
    return tuple(Scenario(f"scenario{k + 1}", values, weight)
                 for k, (values, weight) in enumerate(out))


def robust_value(statistic: str, values: Sequence[Any], weights: Sequence[float], *,
                 maximum: bool, sqrt: Any = math.sqrt, worst: Any = None) -> Any:
    """A robust statistic of an index over weighted scenarios (floats or CasADi).

    mean = Σ w_s f_s; std = sqrt(Σ w_s (f_s − mean)²) (= sqrt(Σ w_s f_s² − mean²), the
    centred form never negative in rounding); worst = max_s f_s (``maximum``) or min_s f_s,
    through ``worst(values, maximum)`` when given (CasADi), else Python's max/min.
    """
    if statistic == "mean":
        return sum(w * f for w, f in zip(weights, values))
    if statistic == "std":
        mean = sum(w * f for w, f in zip(weights, values))
        return sqrt(sum(w * (f - mean) ** 2 for w, f in zip(weights, values)))
    if statistic == "worst":
        if worst is not None:
            return worst(values, maximum)
        return max(values) if maximum else min(values)
    raise ParameterError(f"statistic must be one of {', '.join(PROBLEM_STATISTICS)}; got "
                         f"{statistic!r}")
