"""The Dask cluster a campaign or study flies on: an embedded LocalCluster (its worker a
thread of the command, or worker processes) or a scheduler's, its dashboard's address, and
the checks that make an unusable scheduler one line."""

from __future__ import annotations

from pathlib import Path

from harness.core.errors import HarnessError
from harness.core.threads import ONE_CORE_ENV, one_core

# How long a --scheduler may take to speak once connected to, and to connect (s).
SCHEDULER_ANSWER_S = 10.0


def make_client(workers: int = 2, scheduler: str | None = None,
                local_directory: str | Path | None = None, worker_profiler: bool = False,
                dashboard: bool = True):
    """A Dask client: of the cluster at `scheduler`, else of an embedded LocalCluster of
    `workers` processes with one thread each (JSBSim is not thread-safe) keeping its scratch
    files in `local_directory` (default: the system's temporary folder).

    The embedded workers run without Dask's statistical profiler (a thread sampling every
    worker's stack each 10 ms for the dashboard's Profile page, holding the GIL the flying
    thread needs) unless `worker_profiler`; `benchmarks/bench_campaign.py --worker-profiler`
    measures what it costs.

    Its Dask dashboard listens on 127.0.0.1 only (`dashboard_link`); without `dashboard` it
    has none, and bokeh (about half a second to import, more than the cluster's start) is not
    imported.

    One worker runs as a thread of this process instead: a worker process only isolates,
    and starting one (spawn, then importing numpy, scipy, pandas, pydantic and the harness
    again, and loading JSBSim) costs seconds, as long as 10-20 runs of a short card. Only
    that thread flies JSBSim while the campaign runs (`harness.aircraft.sim.reused_sim` is per
    thread); a crash of JSBSim then ends the command, and re-running it resumes."""
    from distributed import Client, LocalCluster

    if scheduler:
        check_scheduler_answers(scheduler)
        try:
            return Client(scheduler, timeout=f"{SCHEDULER_ANSWER_S}s")
        except OSError as exc:
            raise HarnessError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    if workers < 1:
        raise HarnessError(f"--workers must be >= 1, got {workers}")
    import dask

    config = {"distributed.worker.profile.enabled": worker_profiler}
    if local_directory is not None:
        config["temporary-directory"] = str(local_directory)
    # One worker, one core (`harness.core.threads`): the in-process worker's native pools
    # here, a worker process's through its environment (set before it imports numpy).
    one_core()
    process_env = {"env": dict(ONE_CORE_ENV)} if workers > 1 else {}
    with dask.config.set(config):
        # the scheduler's HTTP server, with the dashboard (bokeh) if asked for, on loopback
        # only, on a free port (`dashboard_link`)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=workers > 1,
                               dashboard_address="127.0.0.1:0",
                               scheduler_kwargs={"dashboard": dashboard},
                               silence_logs=40, **process_env)
    return Client(cluster)


def dashboard_link(client) -> str:
    """The URL of the Dask dashboard: the embedded cluster's (loopback: Dask's own link names
    the host's address, where nothing listens), else the scheduler's."""
    cluster = getattr(client, "cluster", None)
    if cluster is None:
        return client.dashboard_link
    return f"http://127.0.0.1:{cluster.scheduler_info['services']['dashboard']}/status"


def check_scheduler_answers(scheduler: str, limit_s: float = SCHEDULER_ANSWER_S) -> None:
    """Refuse a tcp:// `scheduler` that does not speak within `limit_s` seconds of being
    connected to: a Dask scheduler writes its handshake as soon as it accepts a connection,
    while distributed's own connect waits for it without a bound (a peer that accepts TCP
    and stays silent would hang the campaign until it closes). One-line HarnessError."""
    import socket
    from urllib.parse import urlsplit

    try:
        url = urlsplit(scheduler if "://" in scheduler else f"tcp://{scheduler}")
        if url.scheme != "tcp" or url.hostname is None:
            return  # tls://, inproc://, ...: left to distributed
        with socket.create_connection((url.hostname, url.port or 8786), limit_s) as sock:
            sock.settimeout(limit_s)
            if not sock.recv(1):
                raise HarnessError(f"the Dask scheduler at {scheduler} closed the connection "
                                   f"without answering (not a Dask scheduler?)")
    except TimeoutError:
        raise HarnessError(f"the Dask scheduler at {scheduler} accepted the connection but "
                           f"sent nothing within {limit_s:g} s (not a Dask scheduler, or a "
                           f"stalled one)") from None
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise HarnessError(f"cannot reach the Dask scheduler at {scheduler}: {reason}") from None


def close_client(client) -> None:
    """Close a client from `make_client` and the embedded cluster it owns."""
    cluster = getattr(client, "cluster", None)
    client.close()
    if cluster is not None:
        cluster.close()


def scheduler_lost(client, exc: BaseException) -> bool:
    """Whether a task's exception says the scheduler went away, not that the run failed."""
    from distributed.client import FutureCancelledError

    if isinstance(exc, FutureCancelledError) and exc.reason == "scheduler-connection-lost":
        return True
    return getattr(client, "status", "running") not in ("running", "newly-created")
