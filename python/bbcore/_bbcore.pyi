"""Type stubs of the compiled extension (kept by hand; checked by mypy.stubtest)."""
from os import PathLike
from typing import Any, Callable, final

import numpy as np
import numpy.typing as npt

__all__ = ["Scenario", "SimResult", "__version__", "describing_function", "fit", "linearize", "predict", "simulate", "sweep"]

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
    """Result of :func:`simulate`; arrays are indexed (signal, time)."""

    @property
    def time(self) -> npt.NDArray[np.float64]: ...
    @property
    def states(self) -> npt.NDArray[np.float64]: ...
    @property
    def inputs(self) -> npt.NDArray[np.float64]: ...
    @property
    def theta(self) -> npt.NDArray[np.float64]: ...
    @property
    def modes(self) -> npt.NDArray[np.uint8]: ...
    @property
    def events(self) -> list[dict[str, Any]]: ...
    @property
    def summary(self) -> dict[str, Any]: ...
    @property
    def state_names(self) -> list[str]: ...
    @property
    def law_signals(self) -> dict[str, npt.NDArray[np.float64]]: ...

def simulate(scenario: Scenario) -> SimResult:
    """Simulate a scenario (the GIL is released while it runs)."""

def fit(
    manifest: str | PathLike[str],
    *,
    validate: str | PathLike[str] | None = None,
    progress: Callable[[int, int, str], object] | None = None,
    horizon_s: float | None = None,
) -> dict[str, Any]:
    """The measured-data loop: the fit report of FORMATS.md section 7. `validate`: a second
    log's manifest, on which every step's model is evaluated (the report's "validation").
    `progress(done, total, message)` is called with every step (round, candidates done,
    time left, cross-validation)."""

def predict(manifest: str | PathLike[str], model: dict[str, Any]) -> dict[str, Any]:
    """Evaluate the declared and a fitted model on a log: ``{horizon_s, before, after}``."""

def describing_function(scenario: Scenario) -> dict[str, Any]:
    """Describing-function analysis of the scenario's band (FORMATS.md section 10)."""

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
) -> dict[str, Any]:
    """Sweep parameters by dotted path; a dict of numpy arrays, one row per sample.

    With ``keep_trajectories=True`` the dict also has ``"trajectories"``: per sample a dict
    with ``time`` and ``states`` (n_states x n_t), or None where the sample failed.

    ``start``/``stop`` run only those samples of the plan (the same rows as in the whole
    sweep): the unit of work of :func:`bbcore.distributed.sweep`.
    """

def linearize(
    scenario: Scenario,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The linear model ``(A, B, C, D)`` of the scenario's rig at the origin."""
