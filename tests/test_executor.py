"""The executor every batch runs on: a local pool or a Dask cluster, one interface; the
Dask connection's clear errors (a wrong address, no workers, a web server)."""

import math
import time

import numpy as np
import pytest

import scara_pin as sp
import scara_pin.core.executor as ex
from scara_pin.core.errors import ScaraPinError
from scara_pin.core.executor import Executor
from scara_pin.sim.batch import Failure, run_many


@pytest.mark.parametrize("workers", [1, 2])
def test_every_item_comes_back_once_with_its_index(workers):
    items = [4.0, 9.0, 16.0, 25.0, 36.0]
    with Executor(workers) as executor:
        got = list(executor.imap(math.sqrt, items))
    assert sorted(i for i, _ in got) == list(range(len(items)))
    assert dict(got) == {i: math.sqrt(x) for i, x in enumerate(items)}


@pytest.mark.parametrize("workers", [1, 2])
def test_a_task_that_raises_raises_here(workers):
    with Executor(workers) as executor, \
            pytest.raises(ValueError, match="math domain") as raised:
        list(executor.imap(math.sqrt, [1.0, -1.0, 4.0]))
    assert type(raised.value) is ValueError


def test_runs_on_dask_are_the_runs_on_the_pool_in_the_order_given():
    """run_many on a local Dask cluster: the same results, in the order of the specs, a
    failed run recorded as on the pool; a task's own error is raised as itself, not as a
    lost cluster."""
    from distributed import LocalCluster

    spec = sp.RunSpec("rprr", "linear-1", "pd", t_end=0.05)
    specs = [spec, spec.replace(controller="pd-smc"),
             spec.replace(control_rate=1000.0, gains=sp.THESIS_GAINS, t_end=0.2)]  # diverges
    here = run_many(specs, workers=1, failures="record")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        there = run_many(specs, dask=cluster.scheduler_address, failures="record")
        with Executor(dask=cluster.scheduler_address) as executor, \
                pytest.raises(ValueError, match="math domain") as raised:
            list(executor.imap(math.sqrt, [-1.0]))
        assert type(raised.value) is ValueError  # not our ScaraPinError of a lost cluster
    assert [r.info.controller for r in there[:2]] == ["pd", "pd-smc"]
    for a, b in zip(here[:2], there[:2], strict=True):
        np.testing.assert_array_equal(a.q, b.q)
    assert isinstance(there[2], Failure) and there[2] == here[2]
    assert there[2].status == "diverged"
    with pytest.raises(ScaraPinError, match="is closed; make another"):
        list(executor.imap(math.sqrt, [1.0]))


def test_a_dask_executor_needs_a_scheduler_that_answers():
    with pytest.raises(ScaraPinError, match="the connection was refused"):
        Executor(dask="tcp://127.0.0.1:1")


def test_an_address_that_is_not_a_dask_scheduler_is_a_clear_error(monkeypatch):
    import socket
    import threading

    from distributed import Client


    monkeypatch.setattr(ex, "DASK_CONNECT_S", 1.0)
    server = socket.create_server(("127.0.0.1", 0))
    held = []

    def http_like():  # answers like a web server, then keeps the connection open
        while True:
            conn, _ = server.accept()
            conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 100000\r\n\r\n")
            held.append(conn)

    threading.Thread(target=http_like, daemon=True).start()
    t0 = time.monotonic()
    with pytest.raises(ScaraPinError, match="cannot reach the Dask scheduler"):
        ex._connect(Client, f"tcp://127.0.0.1:{server.getsockname()[1]}")
    assert time.monotonic() - t0 < 20


def test_a_scheduler_without_workers_is_a_clear_error(monkeypatch, capsys):
    from distributed import Client, LocalCluster


    monkeypatch.setattr(ex, "DASK_WORKERS_S", 1.0)
    with LocalCluster(n_workers=0, dashboard_address=None) as cluster:
        with pytest.raises(ScaraPinError, match="has no workers"):
            ex._connect(Client, cluster.scheduler_address)
    assert "waiting up to 1 s for a worker" in capsys.readouterr().err


def test_a_web_server_is_not_taken_for_a_dask_scheduler(monkeypatch):
    import http.server
    import socketserver
    import threading

    from distributed import Client


    monkeypatch.setattr(ex, "DASK_CONNECT_S", 1.0)
    srv = socketserver.ThreadingTCPServer(("127.0.0.1", 0),
                                          http.server.SimpleHTTPRequestHandler)
    srv.daemon_threads = True
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    t0 = time.monotonic()
    with pytest.raises(ScaraPinError, match="no Dask handshake within 1 s"):
        ex._connect(Client, f"tcp://127.0.0.1:{srv.server_address[1]}")
    assert time.monotonic() - t0 < 10
