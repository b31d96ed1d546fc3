"""The Dask path against a dask.distributed.LocalCluster (FMU bytes shipped to the workers)."""
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from gearpair.driver import HEAVY, LIGHT  # noqa: E402
from gearpair.sweep import sweep  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as c:
        yield c


def test_dask_sweep_equals_local(cluster, fmu_path):
    xis = [0.03, 0.08, 0.12, 0.18]
    kw = dict(transient=300, keep=64, progress=False)
    local = sweep(str(fmu_path), LIGHT, "xi", xis, workers=1, **kw)["records"]
    remote = sweep(str(fmu_path), LIGHT, "xi", xis, scheduler=cluster.scheduler_address,
                   chunks_per_worker=2, **kw)
    assert remote["meta"]["scheduler"] == cluster.scheduler_address
    assert [r["xi"] for r in remote["records"]] == xis
    assert [r["poincare"] for r in remote["records"]] == [r["poincare"] for r in local]
    assert [r["class"] for r in remote["records"]] == [r["class"] for r in local]


def test_dask_continuation_and_client_object(cluster, fmu_path):
    from distributed import Client

    with Client(cluster) as client:
        res = sweep(str(fmu_path), HEAVY, "xi", [0.1, 0.15, 0.2], mode="updown",
                    transient=500, keep=32, transient_cont=100, scheduler=client,
                    progress=False)
    modes = [r["mode"] for r in res["records"]]
    assert modes.count("up") == 3 and modes.count("down") == 3
    assert all(r["class"] == "P1" for r in res["records"])
