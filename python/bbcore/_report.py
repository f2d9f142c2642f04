"""The fit report as returned by :func:`bbcore.fit` and :func:`bbcore.predict`."""
from __future__ import annotations

from typing import Any

from ._frames import series_frame


class FitReport(dict):  # type: ignore[type-arg]
    """A dict with the keys of the fit report (FORMATS.md section 7, ``docs/FORMATS.md`` in
    the repository) plus ``"series"``: ``{"t": array (s), "window": array (window index of
    each sample), "u": array (the logged input), OUTPUT: {"measured", "declared", "fitted",
    "residual"}}``, the windowed predictions behind the report's numbers (each window starts
    from its own fitted initial state; ``residual`` = measured - fitted). For
    :func:`bbcore.predict`, ``fitted`` is the prediction of the given model.
    """

    def to_pandas(self) -> Any:
        """The series as a DataFrame: ``t``, ``window``, ``u`` and ``<output>_measured``,
        ``_declared``, ``_fitted``, ``_residual`` per output (SI units). Needs pandas."""
        return series_frame(self["series"])

    @property
    def outputs(self) -> list[str]:
        """The measured outputs (state names) of the series."""
        return [k for k, v in self["series"].items() if isinstance(v, dict)]
