"""``--scheduler ADDRESS``: the dask.distributed Client of ``python -m sim.batch``, or one line why not.

dask's own ``Client(address, timeout=...)`` reports an address that is not one as whatever its
parser trips on (or a TypeError), retries a refused connection until its timeout, keeps retrying
a host name that does not resolve, and waits forever on a port that accepts connections but never
answers. So the address is checked here first (``parse_address``: no network), then the host is
resolved and a TCP connection opened and closed, then the Client is made: all three within
``CONNECT_TIMEOUT_S`` together, the time the message states.
"""

from __future__ import annotations

import logging
import socket
import threading
import time

from sim.errors import UserError

# Resolving, connecting and the Client's handshake together; a scheduler on a LAN or in a cloud answers in < 1 s.
CONNECT_TIMEOUT_S = 5.0
SCHEMES = ("tcp", "tls", "ws", "wss")  # dask's network transports (inproc is one process's own; ucx needs ucx-py)
_EXAMPLE = "tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786"
_GRACE_S = 0.25  # for the Client's thread to hand back what it made at the deadline


def parse_address(address: str) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of ``[SCHEME://]HOST:PORT`` (tcp when no scheme; an IPv6 host in
    brackets, ``tcp://[::1]:8786``), or a one-line UserError naming what is wrong."""

    def bad(problem: str) -> UserError:
        return UserError(f"--scheduler {address!r}: not a scheduler address: {problem}; expected {_EXAMPLE}")

    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEMES:
        raise bad(f"unknown scheme {scheme + '://'!r} (allowed: {', '.join(s + '://' for s in SCHEMES)})")
    if rest.startswith("["):
        host, closed, tail = rest[1:].partition("]")
        if not closed:
            raise bad("an IPv6 host's '[' is not closed by ']'")
        sep, port_text = tail[:1], tail[1:]
        if tail and sep != ":":
            raise bad(f"{tail!r} after the host, where ':PORT' belongs")
    else:
        host, sep, port_text = rest.rpartition(":")
        if ":" in host:
            raise bad("an IPv6 host goes in brackets, as in tcp://[::1]:8786")
    if not sep:
        raise bad("no ':PORT'")
    if not host:
        raise bad("no host")
    if any(char.isspace() or char in "/@?#[]" for char in host):
        raise bad(f"host {host!r} holds a character no host name has")
    if not (port_text.isascii() and port_text.isdigit()) or not 1 <= int(port_text) <= 65535:
        raise bad(f"port {port_text!r} is not a number in 1..65535")
    return scheme, host, int(port_text)


def _within(seconds: float, work):
    """``(finished, result, error)`` of ``work()`` run in a daemon thread, waited for ``seconds``:
    neither name resolution nor dask's handshake has a timeout of its own that always holds."""
    outcome: dict = {}

    def target():
        try:
            outcome["result"] = work()
        except BaseException as error:  # noqa: BLE001 - handed to the caller, which reports it
            outcome["error"] = error

    thread = threading.Thread(target=target, name="sim.batch scheduler connect", daemon=True)
    thread.start()
    thread.join(max(seconds, 0.0))
    return not thread.is_alive(), outcome.get("result"), outcome.get("error")


def _open_and_close(addresses, seconds: float) -> None:
    """A TCP connection to the first of ``addresses`` (getaddrinfo's) that takes one, then closed."""
    error: OSError = OSError("no address")
    deadline = time.monotonic() + seconds
    for family, kind, protocol, _, where in addresses:
        try:
            with socket.socket(family, kind, protocol) as probe:
                probe.settimeout(max(deadline - time.monotonic(), 0.01))
                probe.connect(where)
                return
        except OSError as failed:
            error = failed
    raise error


def connect(address: str):
    """A dask.distributed Client of the scheduler at ``address``, or a one-line UserError that
    names the cause, within ``CONNECT_TIMEOUT_S`` of the call (dask's import aside)."""
    timeout_s = CONNECT_TIMEOUT_S
    _, host, port = parse_address(address)
    try:
        from distributed import Client
    except ImportError:
        raise UserError("--scheduler needs dask.distributed: pip install dask distributed") from None
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    deadline = time.monotonic() + timeout_s
    at = f"cannot connect to the scheduler at {host}:{port}"

    def cannot(reason: str) -> UserError:
        return UserError(f"--scheduler {address!r}: {at}: {reason}")

    def late() -> UserError:
        return cannot(f"no answer within {timeout_s:g} s")

    finished, addresses, error = _within(deadline - time.monotonic(), lambda: socket.getaddrinfo(
        host, port, type=socket.SOCK_STREAM))
    if not finished:
        raise cannot(f"the host name {host!r} did not resolve within {timeout_s:g} s")
    if isinstance(error, socket.gaierror):
        raise cannot(f"unknown host {host!r} ({error.strerror})")
    if error is not None:
        raise cannot(str(error) or type(error).__name__)
    try:
        _open_and_close(addresses, deadline - time.monotonic())
    except ConnectionRefusedError:
        raise cannot("connection refused (nothing listens on that port)") from None
    except TimeoutError:
        raise late() from None
    except OSError as failed:
        raise cannot(failed.strerror or str(failed)) from None
    remaining = deadline - time.monotonic()
    if remaining <= 0:
        raise late()
    finished, client, error = _within(remaining + _GRACE_S, lambda: Client(address, timeout=remaining))
    if not finished:
        raise cannot(f"the port takes connections, but no dask scheduler answered within {timeout_s:g} s")
    if error is not None:
        if not isinstance(error, Exception):
            raise error
        reason = " ".join(str(error).split()) or type(error).__name__
        if isinstance(error, TimeoutError) or reason.startswith("Timed out"):  # dask's, with its own float
            raise late()
        raise cannot(reason[:200])
    return client
