"""bbcore: the ball-and-beam rig as it really behaves (Python bindings of bb-core).

Quick tour::

    import bbcore
    sc = bbcore.Scenario.load("scenarios/he2007_kd1_backlash.toml")
    res = bbcore.simulate(sc)            # SimResult: time, states, modes, events, summary
    df = res.to_pandas()                 # t, x, xd, alpha, ad, x_ref, u, theta, mode, ...
    A, B, C, D = bbcore.linearize(sc)    # at the closed loop's equilibrium
    sys = bbcore.to_control(sc, closed_loop=True)   # python-control StateSpace
    out = bbcore.sweep(sc, {"effect.0.a1": bbcore.Uniform(0.005, 0.01)}, samples=100)
    rep = bbcore.fit("manifest.toml", data=frame)   # measured-data loop on a DataFrame
    bbcore.plot.compare(rep)

The file formats (scenario, manifest, reports) are in ``docs/FORMATS.md`` of the repository;
"section N" in a docstring is a section of that file. Units are SI throughout: m, m/s, rad,
rad/s, s; the input is in the plant's own units (he2007: the motor command scaled by
``input_gain``; yu2009: V).
"""
from __future__ import annotations

import os
from typing import Any, Callable, Mapping

import numpy as np

from . import _bbcore
from ._bbcore import Scenario, SimResult, __version__, describing_function, simulate
from ._enums import Mode, Outcome
from ._errors import AnalysisError, BbError, DataError, IntegrationError, ScenarioError
from ._report import FitReport
from ._specs import Grid, Normal, Uniform, Values, to_engine

__all__ = [
    "AnalysisError",
    "BbError",
    "DataError",
    "FitReport",
    "Grid",
    "IntegrationError",
    "Linearization",
    "Mode",
    "Normal",
    "Outcome",
    "Scenario",
    "ScenarioError",
    "SimResult",
    "Uniform",
    "Values",
    "__version__",
    "describing_function",
    "fit",
    "linearize",
    "plot",
    "predict",
    "simulate",
    "sweep",
    "threshold",
    "to_control",
]



def _columns(data: Any) -> dict[str, np.ndarray] | None:
    """A DataFrame or a dict of 1-D arrays as a dict of float64 arrays."""
    if data is None:
        return None
    if hasattr(data, "columns") and hasattr(data, "__getitem__") and not isinstance(data, Mapping):
        items = [(str(c), data[c]) for c in data.columns]
    elif isinstance(data, Mapping):
        items = [(str(k), v) for k, v in data.items()]
    else:
        raise DataError(f"data: give a pandas DataFrame or a dict of 1-D arrays, not {type(data).__name__}")
    out: dict[str, np.ndarray] = {}
    for name, v in items:
        try:
            a = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise DataError(f"<data>, column \"{name}\": not numbers ({e})") from None
        if a.ndim != 1:
            raise DataError(f"<data>, column \"{name}\": a 1-D column is needed, got shape {a.shape}")
        out[name] = np.ascontiguousarray(a)
    return out


def _manifest(m: Any) -> Any:
    if isinstance(m, Mapping):
        return dict(m)
    return os.fspath(m)


def fit(
    manifest: Any,
    data: Any = None,
    *,
    validate: Any = None,
    progress: Callable[[int, int, str], object] | None = None,
    horizon_s: float | None = None,
    discover: bool | None = None,
) -> FitReport:
    """The measured-data loop: simulate the declared model on the log by windowed prediction,
    find the residual, trace it to the catalogue's effects, add them one by one (BIC and
    blocked cross-validation), refit, and report the error before and after.

    manifest: a path to a measured-data manifest (FORMATS.md section 5) or the manifest as a
        dict; ``[data] file`` may be left out when ``data`` is given.
    data: the log in memory, a pandas DataFrame or a dict of 1-D arrays, its columns named as
        in ``[signals]`` (and ``[data] time_column``), in SI units.
    validate: a second manifest (path or dict, with its own log file) of the same rig: every
        step's model is also evaluated on it (the report's ``"validation"``).
    progress: ``progress(done, total, message)``, called at every step (candidates done, the
        total if the search stops after this round, and the line ``bb fit`` prints).
    horizon_s: the prediction window (s), in place of ``[fit] horizon_s``.
    discover: look beyond the catalogue for named terms (forces on the ball and the beam,
        position-sensor errors) that explain the residual, in every round of the search:
        ``True``; ``None`` (default) or ``False``: the catalogue alone. The report's
        ``"discovery"`` holds the terms proposed and kept, their stability, the residual force
        per window and the residual tests before and after.

    Returns a :class:`FitReport`: the dict of FORMATS.md section 7 plus ``"series"``.
    """
    rep = _bbcore.fit(_manifest(manifest), _columns(data), validate=None if validate is None else _manifest(validate),
                      progress=progress, horizon_s=horizon_s, discover=discover)
    return FitReport(rep)


def predict(manifest: Any, report: Mapping[str, Any], data: Any = None) -> FitReport:
    """Evaluate the manifest's declared model (``before``) and a fitted model (``after``: a
    fit report or its ``"model"``) on a log of the same rig, by windowed prediction.

    manifest and data as in :func:`fit`. Returns a :class:`FitReport` with ``manifest``,
    ``horizon_s``, ``before``, ``after`` (fit % and RMSE per output) and ``series``
    (``fitted`` is the model's prediction).
    """
    return FitReport(_bbcore.predict(_manifest(manifest), dict(report), _columns(data)))


class Linearization(tuple):  # type: ignore[type-arg]
    """``(A, B, C, D)`` of ``x' = A x + B u, y = C x + D u`` about an operating point, with
    names: unpacks as the four matrices (numpy), and has attributes ``A B C D``,
    ``state_names``, ``input_name``, ``output_names`` (the measured positions, ``x_meas``...),
    ``state`` and ``input`` (the operating point), ``reference`` (its set point in m, or None),
    ``residual`` (largest |dx/dt| left there) and ``closed_loop`` (a dict ``A B dt K`` of the
    loop from the reference to the state: sampled ``Ad - Bd K`` with ``dt`` = the sample time
    for a state feedback, the continuous Jacobian with ``dt`` None for a law; None without a
    controller)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: list[str]
    input_name: str
    output_names: list[str]
    state: np.ndarray
    input: float
    reference: float | None
    residual: float
    closed_loop: dict[str, Any] | None

    def __new__(cls, d: dict[str, Any]) -> "Linearization":
        self = super().__new__(cls, (d["A"], d["B"], d["C"], d["D"]))
        for k, v in d.items():
            setattr(self, k, v)
        return self


def linearize(scenario: Scenario, at: Any = None) -> Linearization:
    """The scenario's rig linearised at an operating point (memory effects, the band and dry
    friction, and delays left out; smooth effects, sensor scales and an actuator lag in).

    at: None, the closed loop's equilibrium for the scenario's reference at t = 0 (Newton on
        the right-hand side with the controller's static output); a number, the equilibrium
        for that ball set point (m); ``"origin"``; or ``{"state": [...], "input": u}``.
    The controller's law is ``u = u0 - K (x - x0)`` about the point (``closed_loop["K"]``).
    """
    return Linearization(_bbcore.linearize(scenario, at))


def to_control(scenario: Scenario, closed_loop: bool = False, at: Any = None) -> Any:
    """A python-control ``StateSpace`` of the linearised plant (continuous; input the plant's
    input, outputs the measured positions) or, with ``closed_loop=True``, of the closed loop
    from the reference (m) to the measured positions: discrete with ``dt`` = the sample time
    for a sampled state feedback. States, input and outputs are named. Needs python-control
    (``pip install control``); ``at`` as in :func:`linearize`.
    """
    try:
        import control
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_control needs python-control (pip install control)") from e
    lin = linearize(scenario, at)
    if not closed_loop:
        return control.ss(lin.A, lin.B, lin.C, lin.D, states=lin.state_names, inputs=[lin.input_name],
                          outputs=lin.output_names, name="plant")
    cl = lin.closed_loop
    if cl is None:
        raise AnalysisError("to_control(closed_loop=True): the scenario has no controller")
    return control.ss(cl["A"], cl["B"], lin.C, np.zeros((lin.C.shape[0], 1)), cl["dt"] if cl["dt"] is not None else 0,
                      states=lin.state_names, inputs=["x_ref"], outputs=lin.output_names, name="closed_loop")


def sweep(
    scenario: Scenario,
    params: Mapping[str, Any],
    *,
    samples: int | None = None,
    seed: int = 0,
    threads: int | None = None,
    start: int | None = None,
    stop: int | None = None,
    keep_trajectories: bool = False,
    lhs: bool = False,
    as_frame: bool = False,
    progress: Callable[[int, int], object] | None = None,
) -> Any:
    """Sweep scenario parameters by dotted path (``"effect.0.a2"``, ``"controller.K.0"``).

    params: per path, ``bbcore.Uniform(lo, hi)`` or a ``(lo, hi)`` tuple, ``bbcore.Normal(mean,
        std)``, ``bbcore.Values([...])`` or ``bbcore.Grid(lo, hi, n)``; a plain list or array
        is values (only without ``samples``).
    samples: the number of draws (a Latin hypercube with ``lhs=True``); without it, the grid
        of every parameter's values.
    seed: every sample draws from its own stream: the same rows whatever ``threads``.
    start, stop: run only those rows of the plan (the unit of :func:`bbcore.distributed.sweep`).
    progress: ``progress(done, total)`` after every chunk of 256 samples; an exception it
        raises stops the sweep and is raised here (Ctrl-C stops it too).

    Returns a dict of numpy arrays, one row per sample: every parameter, ``lc_detected``,
    ``lc_frequency_rad_s`` (rad/s), ``lc_peak_to_peak`` (rad, of the limit-cycle signal),
    ``segment_outcomes`` (n x half periods, ``bbcore.Outcome``), ``final_error`` (m),
    ``error`` (the message of a failed sample, else None) and ``sample``; with
    ``keep_trajectories``, ``trajectories``. ``as_frame=True`` gives a pandas DataFrame.
    """
    eng = {k: to_engine(k, v, samples) for k, v in params.items()}
    out = _bbcore.sweep(scenario, eng, samples=samples, seed=seed, threads=threads, start=start,
                        stop=stop, keep_trajectories=keep_trajectories, lhs=lhs, progress=progress)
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


def threshold(sweep_result: Mapping[str, Any], param: str, segment: int = 1) -> float:
    """The value of ``param`` at which half period ``segment`` (1-based) switches between
    settled and oscillating: the cut that misclassifies the fewest samples of the sweep.
    Raises ValueError when the sweep has fewer than two finite values or no such segment."""
    if param not in sweep_result:
        raise ValueError(f"threshold: {param!r} is not a parameter of this sweep")
    seg = np.asarray(sweep_result["segment_outcomes"])
    if seg.ndim != 2 or not 1 <= segment <= seg.shape[1]:
        n = seg.shape[1] if seg.ndim == 2 else 0
        raise ValueError(f"threshold: segment {segment} is not a half period of this sweep (1 to {n})")
    values = np.asarray(sweep_result[param], dtype=float)
    ok = np.array([e is None for e in sweep_result.get("error", [None] * len(values))])
    got = _bbcore.threshold(list(values[ok]), list(seg[ok, segment - 1] == Outcome.SETTLED))
    if got is None:
        raise ValueError("threshold: fewer than two samples")
    return float(got[0])


def __getattr__(name: str) -> Any:
    # bbcore.plot imports matplotlib: loaded on first use.
    if name == "plot":
        import importlib

        return importlib.import_module(".plot", __name__)
    raise AttributeError(f"module 'bbcore' has no attribute {name!r}")
