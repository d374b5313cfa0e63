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
"""

from .errors import ModelError, ParameterError, RegenoptError, SolverError
from .h2 import (INDEX_UNITS, Performance, VehiclePerformance, covariance, evaluate,
                 indices_from_covariance)
from .indices import REGISTRY, IndexSpec, index_spec
from .model import LinearSystem, ModelStructure, assemble, build_model, model_parameters, model_structure
from .params import (
    DAMPER_PRESETS,
    TRANSDUCER_PRESETS,
    VEHICLE_PRESETS,
    Corner,
    HalfCar,
    QuarterCar,
    Transducer,
    ViscousDamper,
    get_transducer,
    get_vehicle,
    load_transducer,
    load_vehicle,
)
from .road import ISO8608_CLASSES, Road
from .units import kmh, mph, to_kmh, to_mph

__version__ = "0.1.0"

__all__ = [
    "RegenoptError", "ParameterError", "ModelError", "SolverError",
    "QuarterCar", "HalfCar", "Corner", "ViscousDamper", "Transducer", "Road", "ISO8608_CLASSES",
    "VEHICLE_PRESETS", "DAMPER_PRESETS", "TRANSDUCER_PRESETS",
    "get_vehicle", "get_transducer", "load_vehicle", "load_transducer",
    "ModelStructure", "LinearSystem", "assemble", "build_model", "model_parameters",
    "model_structure", "covariance", "evaluate", "indices_from_covariance", "Performance",
    "VehiclePerformance", "REGISTRY", "IndexSpec", "index_spec",
    "INDEX_UNITS", "mph", "kmh", "to_mph", "to_kmh", "__version__",
]
