"""A wrong ``--scheduler`` address: one line naming the real cause, exit code 2, within the time
the message states (sim.batch.scheduler; issue 20). Loopback addresses only."""

from __future__ import annotations

import re
import socket
import threading
import time

import distributed  # noqa: F401  (imported here: the timings below are of the connection, not of this import)
import pytest

from sim.batch import __main__ as batch
from sim.batch import scheduler
from sim.errors import UserError

pytestmark = pytest.mark.cluster

MARGIN_S = 1.5  # the loaded test machine's scheduling, on top of a stated time: a bound on a timeout


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _batch(tmp_path, capsys, address: str) -> tuple[int, str]:
    """exit code and stderr of ``python -m sim.batch`` on a small sweep with ``--scheduler address``."""
    path = tmp_path / "sweep.yaml"
    path.write_text("controllers: [pid]\nduration_s: 0.1\n")
    out = tmp_path / "out"
    code = batch.main([str(path), "--out", str(out), "--scheduler", address, "--quiet"])
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"python -m sim.batch: error: --scheduler {address!r}: "), err
    assert "Traceback" not in err and not out.exists()
    return code, err


def _connect(address: str) -> tuple[str, float]:
    """The message of ``scheduler.connect``'s UserError and the seconds it took to come; a call
    still waiting well past its stated time fails the test instead of hanging it."""
    outcome: dict = {}

    def call():
        try:
            outcome["client"] = scheduler.connect(address)
        except UserError as error:
            outcome["message"] = str(error)

    started = time.perf_counter()
    thread = threading.Thread(target=call, daemon=True)
    thread.start()
    thread.join(scheduler.CONNECT_TIMEOUT_S + MARGIN_S + 10)
    elapsed = time.perf_counter() - started
    assert not thread.is_alive(), f"scheduler.connect({address!r}) still waiting after {elapsed:.1f} s"
    assert "message" in outcome, outcome
    return outcome["message"], elapsed


@pytest.mark.parametrize("address, problem", [
    ("nonsense", r"not a scheduler address: no ':PORT'"),
    ("", r"not a scheduler address: no ':PORT'"),
    ("tcp://", r"not a scheduler address: no ':PORT'"),
    ("tcp://:8786", r"not a scheduler address: no host"),
    ("tcp://host:notaport", r"port 'notaport' is not a number in 1\.\.65535"),
    ("tcp://127.0.0.1:0", r"port '0' is not a number in 1\.\.65535"),
    ("tcp://127.0.0.1:99999999999999999999", r"port '99999999999999999999' is not a number in 1\.\.65535"),
    ("tcp://127.0.0.1:8786/", r"port '8786/' is not a number"),
    ("udp://127.0.0.1:8786", r"unknown scheme 'udp://' \(allowed: tcp://, tls://, ws://, wss://\)"),
    ("inproc://x", r"unknown scheme 'inproc://'"),
    ("tcp://::1:8786", r"an IPv6 host goes in brackets"),
    ("tcp://[::1:8786", r"'\[' is not closed"),
    ("tcp://a b:8786", r"host 'a b' holds a character no host name has"),
], ids=["word", "empty", "scheme-only", "no-host", "port-word", "port-0", "port-huge", "slash", "udp", "inproc",
        "ipv6-bare", "ipv6-open", "space"])
def test_an_address_that_is_not_one_is_told_at_once(address, problem):
    message, elapsed = _connect(address)
    assert elapsed < MARGIN_S  # parsed, no network
    assert re.search(problem, message), message
    assert message.endswith("; expected tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786")


def test_a_port_nobody_listens_on_is_refused_at_once():
    port = _free_port()
    message, elapsed = _connect(f"tcp://127.0.0.1:{port}")
    assert elapsed < MARGIN_S  # dask's Client alone retries until its timeout
    assert message == (f"--scheduler 'tcp://127.0.0.1:{port}': cannot connect to the scheduler at 127.0.0.1:{port}: "
                       "connection refused (nothing listens on that port)")


def test_a_host_name_that_does_not_resolve_is_told_at_once():
    message, elapsed = _connect("tcp://something.invalid:8786")
    assert elapsed < MARGIN_S  # dask's Client alone retries until its timeout
    assert message.startswith("--scheduler 'tcp://something.invalid:8786': cannot connect to the scheduler at "
                              "something.invalid:8786: unknown host 'something.invalid' ("), message


@pytest.mark.parametrize("timeout_s", [1.0, 2.5])
def test_a_port_that_takes_connections_but_never_answers_gives_up_at_the_stated_time(monkeypatch, timeout_s):
    # A listening socket that never accepts: the kernel completes the TCP handshake, nobody speaks
    # dask's; dask's Client alone waits there forever.
    monkeypatch.setattr(scheduler, "CONNECT_TIMEOUT_S", timeout_s)
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        port = silent.getsockname()[1]
        message, elapsed = _connect(f"tcp://127.0.0.1:{port}")
    assert message.endswith(f"cannot connect to the scheduler at 127.0.0.1:{port}: the port takes connections, "
                            f"but no dask scheduler answered within {timeout_s:g} s"), message
    assert timeout_s - 0.05 <= elapsed <= timeout_s + MARGIN_S  # the time the message states, kept


@pytest.mark.parametrize("address", ["tcp://host:notaport", "tcp://127.0.0.1:{free}", "tcp://something.invalid:8786",
                                     "tcp://127.0.0.1:{silent}"], ids=["not-an-address", "refused", "unknown-host",
                                                                       "silent"])
def test_sim_batch_says_it_in_one_line_with_exit_code_2_before_any_work(tmp_path, capsys, monkeypatch, address):
    monkeypatch.setattr(scheduler, "CONNECT_TIMEOUT_S", 1.0)
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        address = address.format(free=_free_port(), silent=silent.getsockname()[1])
        code, err = _batch(tmp_path, capsys, address)
    assert code == 2
    assert ("not a scheduler address" if "notaport" in address else "cannot connect to the scheduler at") in err


def test_a_scheduler_at_the_address_gives_a_client_within_the_timeout():
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        started = time.perf_counter()
        client = scheduler.connect(cluster.scheduler_address)
        try:
            assert time.perf_counter() - started < scheduler.CONNECT_TIMEOUT_S
            assert client.scheduler_info()["address"] == cluster.scheduler_address
        finally:
            client.close()
