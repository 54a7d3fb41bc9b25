"""Sweeps on a Dask cluster (jumpctl.study.dask): a LocalCluster of two worker processes."""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time

import pytest

from jumpctl.cli import main
from jumpctl.exceptions import ParameterError
from jumpctl.model.human import HumanSubject
from jumpctl.study import dask as jdask
from jumpctl.study.sweep import SweepSpec, cases_for, load_cases, run_cases

SPEC = SweepSpec(stiffness_N_per_m=(2e5, 8e5, 3.2e6), activation_times_s=(0.6, 0.7, 0.8))


def _same(rows_a: list[dict], rows_b: list[dict]) -> bool:
    def eq(x, y):
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            return True
        return x == y

    return len(rows_a) == len(rows_b) and all(
        a.keys() == b.keys() and all(eq(a[k], b[k]) for k in a)
        for a, b in zip(rows_a, rows_b, strict=True)
    )


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    cases = cases_for([HumanSubject()], SPEC)
    return cases, run_cases(cases, tmp_path_factory.mktemp("serial"), workers=1, progress=False)


@pytest.mark.slow
def test_results_on_the_cluster_equal_a_serial_run(cluster, serial, tmp_path):
    cases, rows = serial
    ex = jdask.connect(cluster.scheduler_address)
    try:
        got = run_cases(cases, tmp_path, executor=ex, progress=False)
    finally:
        ex.shutdown()
    assert _same(got, rows)
    assert sorted(r["case_id"] for r in load_cases(tmp_path / "cases.csv")) == sorted(
        c.case_id for c in cases
    )


def _kill_a_worker_after(cluster, path, n_rows: int, killed: list[int]) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if path.is_file() and path.read_text().count("\n") > n_rows:  # header + n rows
            pid = next(w.pid for w in cluster.workers.values() if w.pid)
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
            return
        time.sleep(0.01)


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_loses_no_case(cluster, serial, tmp_path):
    cases, rows = serial
    killed: list[int] = []
    t = threading.Thread(
        target=_kill_a_worker_after, args=(cluster, tmp_path / "cases.csv", 2, killed)
    )
    ex = jdask.connect(cluster.scheduler_address)
    t.start()
    try:
        got = run_cases(cases, tmp_path, executor=ex, progress=False)
    finally:
        t.join()
        ex.shutdown()
    assert killed, "no worker was killed"
    assert _same(got, rows)  # the killed worker's case ran again on the other worker
    ids = [r["case_id"] for r in load_cases(tmp_path / "cases.csv")]
    assert sorted(ids) == sorted(c.case_id for c in cases)  # each exactly once
    cluster.wait_for_workers(2, timeout=60)  # the nanny restarts the worker


@pytest.mark.slow
def test_resume_and_progress_bar_on_the_cluster(cluster, serial, tmp_path, capsys):
    cases, rows = serial
    ex = jdask.connect(cluster.scheduler_address)
    try:
        run_cases(cases[:4], tmp_path, executor=ex, progress=False)
        capsys.readouterr()
        got = run_cases(cases, tmp_path, executor=ex, progress=True)
    finally:
        ex.shutdown()
    err = capsys.readouterr().err
    assert err.count("\r[") == len(cases) - 4  # only the missing cases were computed
    assert "5/9 cases" in err and "9/9 cases" in err
    assert _same(got, rows)
    ids = [r["case_id"] for r in load_cases(tmp_path / "cases.csv")]
    assert sorted(ids) == sorted(c.case_id for c in cases)


@pytest.mark.slow
def test_cli_sweep_on_a_scheduler(cluster, tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = ["sweep", "--n-k", "3", "--n-t", "3", "--no-progress", "--out", str(out)]
    assert main([*argv, "--scheduler", cluster.scheduler_address]) == 0
    assert len(load_cases(out / "cases.csv")) == 12  # 3 x 3 grid + the subject's own k_AT
    assert (out / "summary.json").is_file()


def test_unreachable_scheduler_is_refused_before_anything_is_written(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(jdask, "CONNECT_TIMEOUT_S", 0.5)
    out = tmp_path / "sweep"
    argv = ["sweep", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "jumpctl: error:" in err and "--scheduler" in err and "tcp://127.0.0.1:9" in err
    assert not out.exists()


def test_without_dask_the_extra_is_named(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails as if not installed
    out = tmp_path / "sweep"
    assert main(["sweep", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and "jumpctl[dask]" in err
    assert not out.exists()


def test_scheduler_and_executor_or_workers_together_are_refused(tmp_path, capsys):
    out = tmp_path / "sweep"
    for extra in (["--workers", "2"], ["--executor", "jumpctl.study.dask:executor"]):
        assert main(["sweep", "--scheduler", "tcp://x:1", *extra, "--out", str(out)]) == 2
        assert "cannot be combined" in capsys.readouterr().err
    assert not out.exists()


def test_executor_factory_without_an_address_names_the_setting(monkeypatch):
    pytest.importorskip("distributed")
    import dask

    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    with dask.config.set({"scheduler-address": None}):
        with pytest.raises(ParameterError, match="DASK_SCHEDULER_ADDRESS"):
            jdask.executor()
