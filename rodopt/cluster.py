"""Where the work runs: in this process, on a LocalCluster, or on an existing Dask cluster.

``map_unordered(fn, items, client=...)`` is the one primitive: it calls ``fn(*item)`` for
every item and yields ``(i, output)`` as each finishes (in order in-process; as they come
back from the workers otherwise, through ``distributed.as_completed``). An exception of one
call is yielded as its output, never raised, so that one lost item never loses the rest.
Batches (chunks of points), studies (meshes) and several sweeps all go through it.

Dask is imported only when a cluster is asked for: an in-process batch never imports it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import uuid
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

IN_PROCESS = "in-process"


class ClusterError(RuntimeError):
    """The cluster asked for cannot be used (no Dask installed, scheduler unreachable)."""


def _distributed():
    try:
        import distributed
    except ImportError:  # pragma: no cover - dask[distributed] is a dependency
        raise ClusterError("workers need dask.distributed: pip install 'dask[distributed]'") from None
    return distributed


def _worker_env() -> dict:
    """Spawned workers find this rodopt even where it is not installed (a checkout on sys.path)."""
    root = str(Path(__file__).resolve().parents[2])
    parts = [root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
    return {"PYTHONPATH": os.pathsep.join(parts)}


@contextlib.contextmanager
def cluster(*, workers: int | None = None, scheduler: str | None = None, client: Any = None) -> Iterator[Any]:
    """A Dask client for the work, or None for in-process work.

    ``client``: used as given (and left open); ``scheduler``: ``tcp://HOST:PORT`` of a running
    scheduler (``dask scheduler``, dask-jobqueue, dask-kubernetes), connected to and left
    running; ``workers``: a LocalCluster of that many single-threaded worker processes,
    started here and shut down at the end."""
    given = sum(x is not None for x in (workers, scheduler, client))
    if given > 1:
        raise ClusterError("give one of workers, scheduler or client")
    if client is not None:
        yield client
        return
    if scheduler is None and workers is None:
        yield None
        return
    d = _distributed()
    if scheduler is not None:
        try:
            from distributed.comm import get_address_host_port, parse_address
            from distributed.comm.registry import get_backend

            # an address that cannot be one fails here, before a client exists (its clean-up
            # would wait for a connection that never comes)
            get_backend(parse_address(scheduler)[0])
            get_address_host_port(scheduler)
        except (ValueError, TypeError) as e:
            raise ClusterError(f"--scheduler {scheduler}: not a scheduler address, e.g. tcp://host:8786 ({e})") from None
        try:
            c = d.Client(scheduler, timeout="10s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as e:  # refused, timed out, or not an address
            raise ClusterError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({e})") from None
        try:
            yield c
        finally:
            c.close()
        return
    if workers < 1:
        raise ClusterError(f"workers: expected a whole number >= 1, got {workers}")
    with warnings.catch_warnings():
        # the scheduler's small HTTP server (health checks) moves off a busy 8787 by itself
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        lc = d.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                            silence_logs=logging.ERROR, env=_worker_env())
    with lc, d.Client(lc, set_as_default=False) as c:
        yield c


def workers_of(client: Any) -> int:
    """How many workers the client's cluster has now (1 in-process)."""
    if client is None:
        return 1
    return max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))


def _on_worker(fn: Callable, args: tuple) -> Any:
    from distributed import get_worker

    try:
        w = get_worker()
        name = str(w.name) if w.name is not None else w.address
    except ValueError:  # not on a worker (a client running tasks itself)
        name = IN_PROCESS
    return fn(*args, worker=name)


def map_unordered(fn: Callable, items: Iterable[tuple], *, client: Any = None, pass_worker: bool = False,
                  key: str = "rodopt") -> Iterator[tuple[int, Any]]:
    """Yield ``(i, fn(*items[i]))`` as each call finishes; an exception is yielded as the output.

    ``pass_worker``: call ``fn(*item, worker=NAME)`` with the name of the worker that runs it
    (``in-process`` here). Items are submitted in order with decreasing priority, so on a
    cluster the first ones start first."""
    items = list(items)
    if client is None:
        for i, args in enumerate(items):
            try:
                yield i, (fn(*args, worker=IN_PROCESS) if pass_worker else fn(*args))
            except Exception as e:  # noqa: BLE001 - handed to the caller as this item's output
                yield i, e
        return
    d = _distributed()
    token = f"{key}-{uuid.uuid4().hex[:12]}"
    futures = []
    for i, args in enumerate(items):
        if pass_worker:
            f = client.submit(_on_worker, fn, args, key=f"{token}-{i}", pure=False, priority=-i)
        else:
            f = client.submit(fn, *args, key=f"{token}-{i}", pure=False, priority=-i)
        futures.append(f)
    index = {f.key: i for i, f in enumerate(futures)}
    pending = set(index)
    try:
        for f in d.as_completed(futures, loop=client.loop):
            i = index[f.key]
            try:
                out = f.result()
            except Exception as e:  # noqa: BLE001 - a task's failure (or a lost worker) is its output
                out = e
            pending.discard(f.key)
            f.release()
            yield i, out
    finally:
        if pending:
            client.cancel([f for f in futures if f.key in pending])
