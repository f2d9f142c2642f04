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
from ._specs import to_engine


def _run_chunk(toml_text: str, params: dict[str, Any], samples: int | None, seed: int, start: int, stop: int,
               lhs: bool = False) -> dict[str, Any]:
    scenario = _bbcore.Scenario.from_toml(toml_text)
    return _bbcore.sweep(scenario, params, samples=samples, seed=seed, threads=1, start=start, stop=stop, lhs=lhs)


def _plan_size(params: dict[str, Any], samples: int | None) -> int:
    if samples is not None:
        return int(samples)
    n = 1
    for v in params.values():
        n *= len(v[1])
    return n


def sweep(
    scenario: _bbcore.Scenario,
    params: dict[str, Any],
    *,
    client: Any,
    samples: int | None = None,
    seed: int = 0,
    chunk: int | None = None,
    lhs: bool = False,
) -> dict[str, Any]:
    """Run :func:`bbcore.sweep` on a Dask ``distributed.Client``; same rows as locally.
    ``params`` as in :func:`bbcore.sweep` (``bbcore.Uniform``, ``Normal``, ``Values``,
    ``Grid``, a ``(lo, hi)`` tuple)."""
    # The engine's tagged tuples: plain Python containers travel cheaply.
    params = {k: to_engine(k, v, samples) for k, v in params.items()}
    total = _plan_size(params, samples)
    if chunk is None:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        chunk = max(1, -(-total // (4 * n_workers)))
    text = scenario.to_toml()
    futures = [
        client.submit(_run_chunk, text, params, samples, seed, start, min(start + chunk, total), lhs, pure=False)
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
