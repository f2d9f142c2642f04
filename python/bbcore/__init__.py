"""bbcore: the ball-and-beam rig as it really behaves (Python bindings of bb-core)."""
from ._errors import AnalysisError, BbError, DataError, IntegrationError, ScenarioError
from typing import Any

from ._bbcore import Scenario, SimResult, __version__, describing_function, fit, linearize, predict, simulate
from ._bbcore import sweep as _sweep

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


def sweep(
    scenario: Scenario,
    params: dict[str, Any],
    *,
    samples: int | None = None,
    seed: int = 0,
    threads: int | None = None,
    start: int | None = None,
    stop: int | None = None,
    keep_trajectories: bool = False,
    as_frame: bool = False,
) -> Any:
    """Sweep scenario parameters by dotted path (see ``bbcore._bbcore.sweep``).

    Returns a dict of numpy arrays, one row per sample; with ``as_frame=True`` a pandas
    DataFrame with one column per parameter and metric (``segment_1`` ... for the outcome of
    each half period), which needs pandas.
    """
    out = _sweep(scenario, params, samples=samples, seed=seed, threads=threads, start=start,
                 stop=stop, keep_trajectories=keep_trajectories)
    if not as_frame:
        return out
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("as_frame=True needs pandas (pip install pandas)") from e
    cols = {k: v for k, v in out.items() if k not in ("segment_outcomes", "trajectories")}
    seg = out["segment_outcomes"]
    for j in range(seg.shape[1]):
        cols[f"segment_{j + 1}"] = seg[:, j]
    return pd.DataFrame(cols)
