"""pandas views of results (pandas is needed only when they are asked for)."""
from __future__ import annotations

from typing import Any

import numpy as np

from ._enums import Mode


def _pandas() -> Any:
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas() needs pandas (pip install pandas)") from e
    return pd


def sim_frame(result: Any) -> Any:
    """``SimResult.to_pandas()``: see its docstring."""
    pd = _pandas()
    cols: dict[str, Any] = {"t": np.asarray(result.time)}
    states = np.asarray(result.states)
    for i, name in enumerate(result.state_names):
        cols[name] = states[i]
    cols["x_ref"] = np.asarray(result.x_ref)
    cols["u"] = np.asarray(result.applied)
    cols["u_cmd"] = np.asarray(result.inputs)
    cols["theta"] = np.asarray(result.theta)
    codes = np.asarray(result.modes).astype(np.int64)
    cols["mode"] = pd.Categorical.from_codes(codes, categories=[m.name for m in Mode])
    for name, v in result.law_signals.items():
        cols[name] = np.asarray(v)
    return pd.DataFrame(cols)


def series_frame(series: dict[str, Any]) -> Any:
    """A report's ``series`` as a DataFrame: ``t``, ``window``, ``u`` and, per output,
    ``<output>_measured``, ``_declared``, ``_fitted``, ``_residual``."""
    pd = _pandas()
    cols: dict[str, Any] = {"t": series["t"], "window": series["window"], "u": series["u"]}
    for name, block in series.items():
        if isinstance(block, dict):
            for k in ("measured", "declared", "fitted", "residual"):
                cols[f"{name}_{k}"] = block[k]
    return pd.DataFrame(cols)
