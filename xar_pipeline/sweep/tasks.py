"""Many independent jobs as Ray tasks, on this machine or a cluster, with a progress bar.

    outcomes = run_tasks(run_job, jobs, address=None, cpus=2)

Ray (https://docs.ray.io) is the distributed engine RL work already runs on (RLlib, Tune);
xar only hands it tasks. ``address=None`` starts a local Ray with ``cpus`` CPUs;
``"auto"``, ``"HOST:PORT"`` or ``"ray://HOST:PORT"`` join a running cluster
(``ray start --head`` on its head node). Each task takes one CPU. A task that fails (an
exception, or its worker process killed) is retried once, then reported with its error;
the others go on.

Ray waits for a cluster that does not answer without end (``ray.init`` has no timeout), so
the address is first reached by a plain TCP connection, given :data:`CONNECT_SECONDS`.
"""

from __future__ import annotations

import socket
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from tqdm import tqdm

from xar_pipeline.errors import XarError, clipped, shown

#: a failed task is run once more: a worker killed by the machine (memory, a node lost) or a
#: one-off error gets a second chance; a second failure is the task's own
RETRIES = 1
#: how long a cluster's address has to accept a connection (a head node answers in ms)
CONNECT_SECONDS = 10.0
#: the port of a ``ray://`` address that names none (Ray's client server's)
CLIENT_PORT = 10001


class ClusterError(XarError):
    """A local Ray cannot be started, or the cluster at ``--address`` cannot be joined."""


@dataclass(frozen=True)
class Outcome:
    item: Any
    result: Any = None
    error: str | None = None  # the last line of what went wrong, after the retry

    @property
    def ok(self) -> bool:
        return self.error is None


def run_tasks(function: Callable[[Any], Any], items: Sequence[Any], *,
              address: str | None = None, cpus: int | None = None,
              label: Callable[[Any], str] = str, description: str = "runs") -> list[Outcome]:
    """``function(item)`` for every item as a Ray task; the outcomes in the order of
    ``items``. ``function`` must be importable by the workers (a module's function) or
    defined in the script that calls this."""
    if not items:
        return []
    if address is not None:
        check_reachable(address)  # before Ray, which would wait for it without end
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        _start(ray, address, cpus)
    try:
        return _run(ray, function, items, label, description)
    except ConnectionError as exc:  # a cluster lost half-way (Ray's client raises these)
        where = "the local Ray" if address is None else f"--address {shown(address)}"
        raise ClusterError(f"{where}: lost the connection to Ray half-way "
                           f"({clipped(' '.join(str(exc).split()), 200)})") from None
    finally:
        if started_here:
            ray.shutdown()


def _run(ray, function: Callable[[Any], Any], items: Sequence[Any],
         label: Callable[[Any], str], description: str) -> list[Outcome]:
    """The tasks of :func:`run_tasks`, on the Ray started or joined, with the progress bar."""
    remote = ray.remote(num_cpus=1, max_retries=RETRIES, retry_exceptions=True)(function)
    pending = {remote.remote(item): i for i, item in enumerate(items)}
    outcomes: list[Outcome | None] = [None] * len(items)
    failed = 0
    with tqdm(total=len(items), desc=description, unit="run", file=sys.stderr,
              dynamic_ncols=True, disable=None) as bar:  # None: no bar off a terminal
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            index = pending.pop(done[0])
            try:
                outcomes[index] = Outcome(items[index], ray.get(done[0]))
            except ray.exceptions.RayError as exc:
                failed += 1
                outcomes[index] = Outcome(items[index], error=_last_line(exc))
                tqdm.write(f"failed after {RETRIES + 1} tries: {label(items[index])}: "
                           f"{outcomes[index].error}", file=sys.stderr)
            bar.set_postfix(failed=failed)
            bar.update()
            if bar.disable:  # no terminal (a batch job's log): a line a run instead
                print(f"{len(items) - len(pending)}/{len(items)} done: {label(items[index])}"
                      f"{' (failed)' if not outcomes[index].ok else ''}", file=sys.stderr,
                      flush=True)
    return outcomes  # type: ignore[return-value]


def map_seeds(function: Callable[[Any], Any], items: Sequence[Any], on_ray: bool = False,
              address: str | None = None, cpus: int | None = None) -> list[Any]:
    """``[function(item) for item in items]``, here or (``on_ray``, or an ``address``) as Ray
    tasks: how a benchmark's seeds go through the sweep's engine. A task that still fails
    after its retry is raised, as it would be here."""
    if not on_ray and address is None:
        return [function(item) for item in items]
    outcomes = run_tasks(function, items, address=address, cpus=cpus, description="seeds")
    failed = [outcome for outcome in outcomes if not outcome.ok]
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(items)} tasks failed; the first: "
                           f"{failed[0].item}: {failed[0].error}")
    return [outcome.result for outcome in outcomes]


def add_ray_options(parser) -> None:
    """A benchmark's ``--ray``, ``--address`` and ``--cpus`` (argparse), for :func:`map_seeds`."""
    parser.add_argument("--ray", action="store_true", help="run the seeds as Ray tasks on a "
                        "local Ray (as xar sweep does)")
    parser.add_argument("--address", help="run the seeds on the Ray cluster at this address "
                        "(auto, HOST:PORT, ray://HOST:PORT)")
    parser.add_argument("--cpus", type=int, help="CPUs of the local Ray (default: all)")


def check_reachable(address: str) -> None:
    """A :class:`ClusterError` unless the cluster ``address`` names (``HOST:PORT``,
    ``ray://HOST[:PORT]``, or ``auto``: the one ``ray start`` last started here) accepts a
    connection within :data:`CONNECT_SECONDS`."""
    host, port = _host_port(address)
    if host is None:  # "auto" with no cluster to find: ray.init says so at once
        return
    try:
        socket.create_connection((host, port), timeout=CONNECT_SECONDS).close()
    except OSError as exc:  # refused, timed out, no route, a host name that does not resolve
        why = exc.strerror or str(exc) or type(exc).__name__
        raise ClusterError(f"--address {shown(address)}: nothing answers at "
                           f"{clipped(f'{host}:{port}', 80)} within {CONNECT_SECONDS:g} s "
                           f"({why}); start a cluster there with ray start --head, or leave "
                           "--address out for a local Ray") from None


def _host_port(address: str) -> tuple[str | None, int]:
    """The host and port ``address`` names; no host for ``auto`` when no cluster is found."""
    text = _auto_address() if address == "auto" else address.removeprefix("ray://")
    if text is None:
        return None, 0
    host, colon, port = text.rpartition(":")
    if not colon and address.startswith("ray://"):
        host, port = text, str(CLIENT_PORT)
    host = host.removeprefix("[").removesuffix("]")  # an IPv6 address, [::1]:6379
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ClusterError(f"--address {shown(address)}: allowed: auto, HOST:PORT or "
                           "ray://HOST[:PORT], e.g. 10.0.0.5:6379")
    return host, int(port)


def _auto_address() -> str | None:
    """The ``HOST:PORT`` that ``ray.init(address="auto")`` would join (``RAY_ADDRESS``, or
    the cluster ``ray start`` last started here); None if there is none, or Ray no longer
    offers the look-up (then ray.init finds it alone)."""
    try:
        from ray._private.services import canonicalize_bootstrap_address

        return canonicalize_bootstrap_address("auto")
    except Exception:  # noqa: BLE001 - none found (ConnectionError), or another Ray
        return None


def _start(ray, address: str | None, cpus: int | None) -> None:
    """``ray.init`` for a local Ray of ``cpus`` CPUs or the cluster at ``address``; a
    cluster that cannot be reached is a :class:`ClusterError` of one line."""
    options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                               "logging_level": "warning"}
    if address is None:
        options["num_cpus"] = cpus
    started = time.perf_counter()
    try:
        # "local": a new Ray of its own, never a cluster named by RAY_ADDRESS or the last one
        # `ray start` started on this machine (which ray.init() with no address joins)
        ray.init(address="local" if address is None else address, **options)
    # OSError: ConnectionError and TimeoutError among them, as Ray's client raises them
    except (OSError, RuntimeError, ValueError, ray.exceptions.RayError) as exc:
        reason = clipped(" ".join(str(exc).split()), 200)
        if address is None:
            raise ClusterError(f"cannot start a local Ray ({reason})") from None
        raise ClusterError(f"--address {shown(address)}: cannot join a Ray cluster there "
                           f"({reason}); start one with ray start --head, or leave --address "
                           "out for a local Ray; a cluster with token authentication (Ray's "
                           "default) needs RAY_AUTH_MODE=token and its token "
                           "(~/.ray/auth_token or RAY_AUTH_TOKEN) here") from None
    if address is not None and cpus is not None:
        print(f"note: --cpus {cpus} is ignored with --address: the cluster has "
              f"{int(ray.cluster_resources().get('CPU', 0))} CPUs", file=sys.stderr)
    print(f"ray: {int(ray.cluster_resources().get('CPU', 0))} CPUs, ready in "
          f"{time.perf_counter() - started:.1f} s", file=sys.stderr)


def _last_line(exc: Exception) -> str:
    """The line a person needs from a Ray error: the exception the task raised, or that its
    worker died."""
    cause = getattr(exc, "cause", None)
    if isinstance(cause, BaseException):
        return clipped(f"{type(cause).__name__}: {' '.join(str(cause).split())}", 300)
    lines = [line for line in str(exc).splitlines() if line.strip()]
    return clipped(lines[-1].strip() if lines else type(exc).__name__, 300)
