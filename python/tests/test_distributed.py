"""bbcore.distributed.sweep on a real LocalCluster with two worker processes."""
import numpy as np
import pytest

bbcore = pytest.importorskip("bbcore")
distributed = pytest.importorskip("distributed")

import bbcore.distributed  # noqa: E402
from conftest import ROOT  # noqa: E402


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_distributed_equals_local(client):
    sc = bbcore.Scenario.load(ROOT / "scenarios" / "he2007_kd1_deadzone_square.toml").with_overrides(
        {"sim.t_end": 40.0, "sim.log_dt": 0.05}
    )
    params = {"effect.0.a2": (0.006, 0.0072), "effect.0.a1": (0.0065, 0.0075)}
    local = bbcore.sweep(sc, params, samples=60, seed=11)
    dist = bbcore.distributed.sweep(sc, params, client=client, samples=60, seed=11, chunk=7)
    assert set(dist) == set(local)
    for k, v in local.items():
        if k == "error":
            assert dist[k] == v
        else:
            np.testing.assert_array_equal(dist[k], v, err_msg=k)
    assert len(client.scheduler_info()["workers"]) == 2
