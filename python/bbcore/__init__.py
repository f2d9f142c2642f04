"""bbcore: the ball-and-beam rig as it really behaves (Python bindings of bb-core)."""
from ._errors import AnalysisError, BbError, DataError, IntegrationError, ScenarioError
from ._bbcore import Scenario, SimResult, __version__, describing_function, fit, linearize, predict, simulate, sweep

__all__ = [
    "AnalysisError",
    "BbError",
    "DataError",
    "IntegrationError",
    "Scenario",
    "ScenarioError",
    "SimResult",
    "__version__",
    "describing_function",
    "fit",
    "linearize",
    "predict",
    "simulate",
    "sweep",
]
