"""Sweeps on a Dask cluster.

The samples are cut into chunks of consecutive indices; each chunk travels to a worker as
the scenario's TOML text plus its index range, and the worker runs exactly those samples of
the plan with ``bbcore.sweep(..., start=, stop=)``. Every sample draws from its own random
stream, so the result equals the local ``bbcore.sweep`` with the same seed, whatever the
number of workers or the chunk size.

On several machines: start a scheduler (``dask scheduler``) and, on each machine, workers
pointed at it (``dask worker tcp://SCHEDULER:8786``), in environments where ``bbcore`` is
installed; then ``client = distributed.Client("tcp://SCHEDULER:8786")`` and pass it here.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from . import _bbcore


def _run_chunk(toml_text: str, params: dict[str, Any], samples: int | None, seed: int, start: int, stop: int) -> dict[str, Any]:
    scenario = _bbcore.Scenario.from_toml(toml_text)
    return _bbcore.sweep(scenario, params, samples=samples, seed=seed, threads=1, start=start, stop=stop)


def _plan_size(params: dict[str, Any], samples: int | None) -> int:
    if samples is not None:
        return int(samples)
    n = 1
    for v in params.values():
        n *= len(np.atleast_1d(np.asarray(v, dtype=float)))
    return n


def sweep(
    scenario: _bbcore.Scenario,
    params: dict[str, Any],
    *,
    client: Any,
    samples: int | None = None,
    seed: int = 0,
    chunk: int | None = None,
) -> dict[str, Any]:
    """Run :func:`bbcore.sweep` on a Dask ``distributed.Client``; same rows as locally."""
    # Plain Python containers travel cheaply; arrays become lists.
    params = {k: (tuple(v) if isinstance(v, tuple) else list(np.asarray(v, dtype=float))) for k, v in params.items()}
    total = _plan_size(params, samples)
    if chunk is None:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        chunk = max(1, -(-total // (4 * n_workers)))
    text = scenario.to_toml()
    futures = [
        client.submit(_run_chunk, text, params, samples, seed, start, min(start + chunk, total), pure=False)
        for start in range(0, total, chunk)
    ]
    parts = client.gather(futures)
    out: dict[str, Any] = {}
    for key in parts[0]:
        if key == "error":
            out[key] = [e for p in parts for e in p[key]]
        elif key == "segment_outcomes":
            out[key] = np.concatenate([p[key] for p in parts], axis=0)
        else:
            out[key] = np.concatenate([p[key] for p in parts])
    return out
