"""Jobs as Ray tasks (``--ray ADDRESS`` of ``rgb2dmp episodes`` and ``generate-demos``).

One task a job, results in finishing order, like the spawned pool of `worker_pool.worker_results`:
the same job function runs on the same job, so a seeded job gives the same result on either
backend.
Each worker process runs the initializer once (the pool's per-worker setup: one torch thread,
a loaded policy) before its first job of the run. A task whose worker process dies (killed,
out of memory) is rerun, up to RAY_RETRIES times; its job's one result comes back once.

Ray is an optional extra (``pip install -e ".[ray]"``; a ``ray://`` address also needs the Ray
client, ``pip install "ray[client]"``); docs/scaling.md says how to start a cluster and point a
run at it. An address is checked before any work (`ray_settings`): its form, and that the
cluster's port accepts a connection within RAY_CONNECT_TIMEOUT_S (Ray itself retries an address
where nothing answers for minutes).
"""

from __future__ import annotations

import argparse
import functools
import itertools
import os
import socket
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from rgb2dmp.system.errors import InputError

__all__ = [
    "RAY_CONNECT_TIMEOUT_S",
    "RAY_RETRIES",
    "add_ray_argument",
    "import_ray",
    "ray_results",
    "ray_settings",
]

RAY_RETRIES = 3
"""Reruns of a task whose worker process died (Ray's ``max_retries``)."""

RAY_CONNECT_TIMEOUT_S = 10.0
"""How long the port of a ``--ray HOST:PORT`` or ``ray://HOST:PORT`` address is given to accept
a connection, s."""

_RUNS = itertools.count()
"""Numbers the runs of this driver process: a worker initialises once per run."""

_WORKER_RUN: tuple[int, int] | None = None
"""The run whose initializer this worker process ran last."""


def add_ray_argument(parser: argparse.ArgumentParser) -> None:
    """Adds ``--ray ADDRESS`` (default: the local spawned pool)."""
    parser.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help="run each job as a Ray task on the cluster at ADDRESS (host:port, ray://host:port "
        "with the ray[client] extra, auto), or 'local': a new local cluster of --workers CPUs; "
        "needs the ray extra",
    )


def import_ray():
    """The ray module.

    Raises:
        InputError: Ray is not installed.
    """
    try:
        import ray  # lazy: an optional dependency (the ray extra), needed with --ray only
    except ImportError:
        raise InputError('--ray needs Ray, an optional extra: pip install -e ".[ray]"') from None
    return ray


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of ``HOST:PORT`` or ``ray://HOST:PORT`` (an IPv6 host in brackets), else
    None."""
    host, colon, port = address.removeprefix("ray://").rpartition(":")
    host = host.removeprefix("[").removesuffix("]")
    if not (colon and host and port.isdigit() and 0 < int(port) < 65536):
        return None
    return host, int(port)


def ray_settings(address: str | None) -> dict:
    """A run's settings entry for ``--ray``: {} without it, else {"ray": address}, once Ray is
    found, the address is one Ray takes and a cluster answers there (so that a run stops
    before any work).

    Raises:
        InputError: an address given and Ray not installed; an address that is none of
            HOST:PORT, ray://HOST:PORT, auto and local; a ray:// address without the Ray
            client (the ray[client] extra); a port that accepts no connection within
            RAY_CONNECT_TIMEOUT_S.
    """
    if address is None:
        return {}
    import_ray()
    if address not in ("local", "auto") and _host_port(address) is None:
        raise InputError(
            f"--ray must be HOST:PORT, ray://HOST:PORT, auto or local; got {address!r}"
        )
    if address.startswith("ray://"):
        try:
            # lazy: an optional dependency, the Ray client's transport (the ray[client] extra)
            import grpc  # noqa: F401
        except ImportError:
            raise InputError(
                f'--ray {address}: a ray:// address needs the Ray client: pip install "ray[client]"'
            ) from None
    _check_answers(address)
    return {"ray": address}


def _no_cluster(address: str, reason: str) -> InputError:
    return InputError(
        f"--ray {address}: no Ray cluster answers there ({reason}); start one with `ray start "
        "--head`, or give --ray local"
    )


@functools.cache
def _check_answers(address: str) -> None:
    """Raises InputError unless the port of a HOST:PORT address (its form checked) accepts a
    TCP connection within RAY_CONNECT_TIMEOUT_S ("local" and "auto" pass); once it has, the
    address is not probed again in this process."""
    if address in ("local", "auto"):
        return
    try:
        socket.create_connection(_host_port(address), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except TimeoutError:
        raise _no_cluster(address, f"no connection within {RAY_CONNECT_TIMEOUT_S:g} s") from None
    except OSError as error:
        raise _no_cluster(address, error.strerror or str(error)) from None


def _run_in_worker(
    run: tuple[int, int],
    initializer: Callable[..., None],
    initargs: tuple,
    function: Callable[[Any], Any],
    job: Any,
) -> Any:
    global _WORKER_RUN
    if _WORKER_RUN != run:
        initializer(*initargs)
        _WORKER_RUN = run
    return function(job)


@contextmanager
def ray_results(
    function: Callable[[Any], Any],
    jobs: Sequence,
    address: str,
    *,
    workers: int,
    tasks_per_worker: int | None,
    initializer: Callable[..., None],
    initargs: tuple = (),
) -> Iterator[Iterator[Any]]:
    """Runs `function` on every job as one Ray task (one CPU each) and yields the results in
    finishing order.

    Connects to the cluster at `address` ("local": starts one of `workers` CPUs; any other
    address leaves the number of parallel tasks to the cluster), unless this process is
    connected already; on leaving, cancels what is still pending and disconnects (stopping a
    cluster it started). A worker process is replaced after `tasks_per_worker` jobs (None:
    never). Worker output goes to Ray's log files, not to this process's stdout.

    Raises:
        InputError: Ray is not installed, `address` is refused by `ray_settings`, or Ray does
            not connect there (its own error, such as a missing authentication token, passed
            on).
    """
    ray = import_ray()
    connected = not ray.is_initialized()
    if connected:
        ray_settings(address)
        try:
            ray.init(
                address=address,
                num_cpus=workers if address == "local" else None,
                include_dashboard=False,
                log_to_driver=False,
            )
        except ray.exceptions.AuthenticationError as error:
            raise InputError(f"--ray {address}: {error}") from None
        except ConnectionError as error:
            raise _no_cluster(address, str(error).splitlines()[0]) from None
    task = ray.remote(num_cpus=1, max_retries=RAY_RETRIES, max_calls=tasks_per_worker or 0)(
        _run_in_worker
    )
    run = (os.getpid(), next(_RUNS))
    pending = [task.remote(run, initializer, initargs, function, job) for job in jobs]

    def results() -> Iterator[Any]:
        nonlocal pending
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])

    try:
        yield results()
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if connected:
            ray.shutdown()
