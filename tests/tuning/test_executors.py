"""Executors with real worker processes and a real Dask LocalCluster (loopback, 2 worker
processes): the same evaluations as in process, the same GA result, and runs that survive
a worker killed mid-run. Short simulations (1.0 s horizon, 2e-4 s step), stated here.
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from fuzzyride.tuning.driver import tune
from fuzzyride.tuning.evaluation import STATUSES, EvaluateCandidate, TuningSettings
from fuzzyride.tuning.executors import (
    DaskExecutor,
    InlineExecutor,
    ProcessExecutor,
    make_executor,
)
from fuzzyride.tuning.space import SearchSpace

SHORT = {"stop_time": 1.0, "step": 2e-4}
RUN = {"population": 4, "generations": 3, "seed": 5}
S2 = TuningSettings(space=SearchSpace(2), **SHORT)


@pytest.fixture(scope="module")
def settings(fmus):
    return S2.with_open_loop(fmus)


@pytest.fixture(scope="module")
def task(settings, fmus):
    return EvaluateCandidate(settings, fmus)


@pytest.fixture(scope="module")
def candidates(settings):
    s = settings.space
    xs = list(s.xl + (s.xu - s.xl) * np.random.default_rng(3).random((4, s.n_var)))
    xs[1] = np.array([0.5, 0.0, 1.0, 1.0])  # zero-width transition: a penalty
    return xs


@pytest.fixture(scope="module")
def inline_results(task, candidates):
    with InlineExecutor() as ex:
        ex.start(task)
        return ex.map(candidates)


@pytest.fixture(scope="module")
def inline_run(fmus):
    return tune(S2, workers=0, fmus=fmus, **RUN)


def test_make_executor():
    assert isinstance(make_executor(0), InlineExecutor)
    assert isinstance(make_executor(2), ProcessExecutor) and make_executor(2).workers == 2
    assert isinstance(make_executor(1, scheduler="tcp://127.0.0.1:1"), DaskExecutor)
    with pytest.raises(ValueError):
        make_executor(-1)
    with pytest.raises(RuntimeError, match="before start"):
        InlineExecutor().map([[0.5, 0.5, 1.0, 1.0]])


def test_inline_results(inline_results):
    assert inline_results[1].status == "ordering"
    assert sum(ev.ok for ev in inline_results) >= 2  # random candidates: some may diverge
    assert all(ev.status in STATUSES and (ev.ok or ev.message) for ev in inline_results)


def test_process_pool_survives_a_killed_worker(task, candidates, inline_results):
    """Two spawned workers give the in-process numbers; a worker SIGKILLed mid-map is
    replaced and its candidates are evaluated again, not penalised."""
    with ProcessExecutor(2) as ex:
        ex.start(task)
        assert ex.map(candidates) == inline_results
        killed = []

        def kill_one(i, ev):
            if not killed:
                pid = ex.worker_pids()[0]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        again = ex.map(candidates * 2, on_result=kill_one)
        assert killed and ex.pool_restarts >= 1
        assert again == inline_results * 2
        assert killed[0] not in ex.worker_pids()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    distributed = pytest.importorskip("distributed")
    import dask

    # the workers' scratch space in the test's folder, not TMPDIR's dask-scratch-space
    with dask.config.set({"temporary-directory": str(tmp_path_factory.mktemp("dask"))}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     host="127.0.0.1", dashboard_address=None,
                                     silence_logs=50) as c:
        yield c


def test_dask_cluster_run_equals_the_in_process_run(cluster, fmus, inline_run):
    result = tune(S2, scheduler=cluster.scheduler_address, fmus=fmus, **RUN)
    assert result.best == inline_run.best
    assert result.design.to_dict() == inline_run.design.to_dict()
    assert result.history == inline_run.history


def test_dask_run_of_the_native_fmus_equals_the_python_fmus_run(cluster, native_fmus,
                                                                 inline_run):
    """The native FMUs shipped to the Dask workers: the GA's history bit for bit."""
    result = tune(S2, scheduler=cluster.scheduler_address, fmus=native_fmus, **RUN)
    assert result.history == inline_run.history and result.best == inline_run.best


def test_dask_run_survives_a_killed_worker(cluster, fmus, inline_run):
    from distributed import Client

    with Client(cluster, set_as_default=False) as client:
        ex = DaskExecutor(client=client)
        pids = client.run(os.getpid)
        assert len(pids) == 2
        killed = []

        def kill_in_generation_2(done, total, ev, seen=[]):  # noqa: B006 - a counter
            seen.append(ev)
            if len(seen) == 5 and not killed:  # first result of generation 2
                pid = next(iter(pids.values()))
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        result = tune(S2, executor=ex, fmus=fmus, on_evaluation=kill_in_generation_2, **RUN)
        assert killed
        assert result.evaluations == 12
        assert result.best == inline_run.best  # the killed worker's tasks were rescheduled
        assert result.history == inline_run.history
        client.wait_for_workers(2, timeout=60)
        assert killed[0] not in client.run(os.getpid).values()
