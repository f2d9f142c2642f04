"""Type stubs of the compiled extension (kept by hand; checked by mypy.stubtest)."""
from os import PathLike
from typing import Any, Callable, final

import numpy as np
import numpy.typing as npt

__all__ = ["Scenario", "SimResult", "__version__", "describing_function", "fit", "linearize", "predict", "simulate", "sweep", "threshold"]

__version__: str

@final
class Scenario:
    """A validated scenario (FORMATS.md section 3). Immutable."""

    @staticmethod
    def from_toml(text: str) -> Scenario:
        """Parse a scenario from TOML text; raises ScenarioError naming the field."""
    @staticmethod
    def load(path: str | PathLike[str]) -> Scenario:
        """Load a scenario file."""
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Scenario:
        """Parse a scenario from a dict with the file's structure."""
    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A copy with parameters replaced by dotted path (``{"effect.0.a2": 0.0063}``)."""
    def to_toml(self) -> str:
        """The scenario as TOML text."""
    @property
    def state_names(self) -> list[str]:
        """Names of the states, in order."""

@final
class SimResult:
    """Result of :func:`simulate`: arrays indexed (signal, time), logged every ``sim.log_dt``."""

    @property
    def time(self) -> npt.NDArray[np.float64]:
        """Log times (s), shape (n,)."""
    @property
    def states(self) -> npt.NDArray[np.float64]:
        """States (SI units: m, m/s, rad, rad/s; ``state_names`` gives the order), shape
        (n_states, n)."""
    @property
    def inputs(self) -> npt.NDArray[np.float64]:
        """Controller output (or open-loop input) held at the log times, in the plant's input
        units (he2007: N m per ``input_gain``; yu2009: V), shape (n,)."""
    @property
    def applied(self) -> npt.NDArray[np.float64]:
        """Input reaching the plant at the log times (after ``input_delay``, before saturation
        and actuator lag), shape (n,)."""
    @property
    def x_ref(self) -> npt.NDArray[np.float64]:
        """Reference of the ball position at the log times (m), shape (n,)."""
    @property
    def theta(self) -> npt.NDArray[np.float64]:
        """Angle the ball sees (rad): the band's output plus ``angle_offset``, shape (n,)."""
    @property
    def modes(self) -> npt.NDArray[np.uint8]:
        """Mode codes (``bbcore.Mode``): bits 0-1 the band (0 hold, 1 contact+, 2 contact-,
        3 Omega), bit 2 beam stuck, bit 3 ball stuck; shape (n,), uint8."""
    @property
    def events(self) -> list[dict[str, Any]]:
        """Every located event, in time order: dicts with ``t`` (s), ``guard`` (the guard's
        name), ``from`` and ``to`` (mode codes, ``bbcore.Mode``)."""
    @property
    def summary(self) -> dict[str, Any]:
        """The run summary (FORMATS.md section 8)."""
    @property
    def state_names(self) -> list[str]:
        """Names of the states, in the order of ``states``' rows."""
    @property
    def law_signals(self) -> dict[str, npt.NDArray[np.float64]]:
        """The controller law's own signals at the log times (``Hd``, ``Vd`` of IDA-PBC, ...)."""
    def to_pandas(self) -> Any:
        """The run as a pandas DataFrame, one row per log time: ``t`` (s), the state names,
        ``x_ref`` (m), ``u`` (the applied input), ``u_cmd`` (the controller's output),
        ``theta`` (rad), ``mode`` (categorical, ``bbcore.Mode`` names) and the law's signals.
        Needs pandas."""

def simulate(scenario: Scenario) -> SimResult:
    """Simulate a scenario: the sampled-data loop with its hybrid plant, every mode switch
    located, from ``[initial]`` to ``sim.t_end``. Raises ``IntegrationError`` when the run
    cannot be continued (the ball leaves the beam, a step budget is spent). The GIL is
    released while it runs."""

def fit(
    manifest: str | PathLike[str] | dict[str, Any],
    data: dict[str, Any] | None = None,
    *,
    validate: str | PathLike[str] | dict[str, Any] | None = None,
    progress: Callable[[int, int, str], object] | None = None,
    horizon_s: float | None = None,
    discover: bool | None = None,
) -> dict[str, Any]:
    """The measured-data loop on a manifest (path or dict): the fit report of FORMATS.md
    section 7 plus ``"series"``. ``discover``: look beyond the catalogue for named terms
    (``True``: in every round; ``None`` or ``False``: the catalogue alone). ``data``: the log as a dict of 1-D float arrays, in place of
    the CSV. ``validate``: a second log's manifest, on which every step's model is evaluated
    (the report's ``"validation"``). ``progress(done, total, message)`` is called with every
    step (round, candidates done, time left, cross-validation)."""

def predict(
    manifest: str | PathLike[str] | dict[str, Any],
    model: dict[str, Any],
    data: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Evaluate the declared and a fitted model on a log:
    ``{manifest, horizon_s, before, after, series}``."""

def describing_function(scenario: Scenario) -> dict[str, Any]:
    """Describing-function analysis of the scenario's band against its loop (FORMATS.md
    section 10): ``nonlinearity``, ``intersections`` (``omega_rad_s`` in rad/s,
    ``amplitude`` of alpha in rad, ``stable``), ``approximations``, and the curves as numpy
    arrays: ``nyquist_omega`` (rad/s), ``nyquist_minus_g`` (complex), ``locus_amplitude``
    (rad), ``locus_minus_inv_n`` (complex)."""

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
    lhs: bool = False,
    progress: Callable[[int, int], object] | None = None,
) -> dict[str, Any]:
    """Sweep parameters by dotted path; a dict of numpy arrays, one row per sample.

    Each parameter: ``(lo, hi)`` or ``("uniform", lo, hi)``, ``("normal", mean, std)``,
    ``("values", [...])`` or a sequence of values. With ``samples``, that many draws (a Latin
    hypercube with ``lhs=True``); without, the grid of every parameter's values.

    With ``keep_trajectories=True`` the dict also has ``"trajectories"``: per sample a dict
    with ``time`` and ``states`` (n_states x n_t), or None where the sample failed.

    ``start``/``stop`` run only those samples of the plan (the same rows as in the whole
    sweep): the unit of work of :func:`bbcore.distributed.sweep`. ``progress(done, total)``
    is called after every chunk; an exception it raises stops the sweep.
    """

def threshold(values: list[float], outcome: list[bool]) -> tuple[float, int, bool] | None:
    """The value at which a binary outcome switches: ``(cut, misclassified, outcome_below)``,
    or None with fewer than two finite values."""

def linearize(scenario: Scenario, at: float | str | dict[str, Any] | None = None) -> dict[str, Any]:
    """The linear model of the scenario's rig at an operating point, as a dict: ``A B C D``,
    ``state_names``, ``input_name``, ``output_names``, ``state``, ``input``, ``reference``,
    ``residual`` and ``closed_loop`` (``A B dt K`` or None). ``at``: None (the closed loop's
    equilibrium), a set point (m), ``"origin"`` or ``{"state": [...], "input": u}``."""
