"""regenopt: design of regenerative (energy-harvesting) vehicle suspension dampers.

Exact H2 analysis of a stochastic quarter car or half car (pitch plane, exact wheelbase delay)
on an ISO 8608 road with passive dampers or electromagnetic transducers (load resistance,
inductance, inertance, parasitic damping).

Examples
--------
>>> import regenopt as ro
>>> car = ro.get_vehicle("zuo2013-midsize")
>>> perf = ro.evaluate(car, ro.ViscousDamper(c=1388.0), ro.Road.zuo2013(64e-7), ro.mph(60))
>>> round(perf.power_mechanical_W, 2)      # pi * Gr * V * k1
98.2

The Pareto, load-resistance, active-bound and batch entry points (``solve_front``,
``get_problem``, ``select_load_resistance``, ``active_front``, ``batch_evaluate`` ...) are
attributes of the package too; they are imported on first use, so ``import regenopt`` stays
fast.

>>> ro.solve_front is __import__("regenopt.optimize").optimize.solve_front
True
"""

from importlib import import_module as _import_module

from .errors import ModelError, ParameterError, RegenoptError, SolverError
from .indices import REGISTRY, IndexSpec, index_spec
from .units import kmh, mph, to_kmh, to_mph

__version__ = "0.1.0"

#: Names imported on first access (module ``__getattr__``), by module. The first four
#: (the model and its evaluation) load numpy; the others CasADi, cvxpy and scipy.optimize.
#: ``import regenopt`` itself loads neither, so the command line is in its own code (which
#: turns a Ctrl-C into exit status 130) before any of them loads.
_LAZY_MODULES: dict[str, tuple[str, ...]] = {
    "h2": ("INDEX_UNITS", "Performance", "VehiclePerformance", "covariance", "evaluate",
           "indices_from_covariance"),
    "model": ("LinearSystem", "ModelStructure", "assemble", "build_model", "model_parameters",
              "model_structure"),
    "params": ("DAMPER_PRESETS", "TRANSDUCER_PRESETS", "VEHICLE_PRESETS", "Corner", "HalfCar",
               "QuarterCar", "Transducer", "ViscousDamper", "get_transducer", "get_vehicle",
               "load_transducer", "load_vehicle"),
    "road": ("ISO8608_CLASSES", "Road"),
    "optimize": ("solve_front", "get_problem", "load_problem", "DesignProblem", "Variable",
                 "Objective", "Constraint", "Front", "FrontPoint", "PROBLEM_PRESETS",
                 "METHODS", "hypervolume", "nondominated_mask"),
    "resistance": ("select_load_resistance", "select_for_mix", "analyse_resistance",
                   "resistance_sweep", "schedule_resistance", "select_axle_resistances",
                   "schedule_axle_resistances", "closed_form_resistance",
                   "power_optimal_resistance", "load_mix", "Limits", "OperatingCondition",
                   "OperatingMix", "ResistanceChoice", "AxleResistanceChoice"),
    "lmi": ("active_front", "active_plant", "weight_sweep", "half_car_weight_sweep",
            "ActiveDesign", "ActiveWeights", "ObjectiveScales"),
    "batch": ("batch_evaluate", "BatchEvaluator", "BatchResult"),
    "sanity": ("warnings_for",),
    "_sweep": ("sweep", "load_sweep", "SweepSpec"),
}
_LAZY: dict[str, str] = {name: module for module, names in _LAZY_MODULES.items()
                         for name in names}


def __getattr__(name: str):
    """Import a lazy entry point (:data:`_LAZY_MODULES`) or a submodule (``regenopt.tracks``
    after ``import regenopt``) on first access."""
    module = _LAZY.get(name)
    if module is None:
        if not name.startswith("_"):
            try:
                return _import_module(f".{name}", __name__)
            except ModuleNotFoundError as exc:
                if exc.name != f"{__name__}.{name}":
                    raise
        raise AttributeError(f"module 'regenopt' has no attribute {name!r}")
    value = getattr(_import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})

__all__ = [
    "RegenoptError", "ParameterError", "ModelError", "SolverError",
    "REGISTRY", "IndexSpec", "index_spec", "mph", "kmh", "to_mph", "to_kmh", "__version__",
    *_LAZY,
]
