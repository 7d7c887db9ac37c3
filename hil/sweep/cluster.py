# SPDX-License-Identifier: GPL-3.0-or-later
"""The seeds of a sweep as Ray tasks (``hil sweep --ray ADDRESS``, or ``--ray local``: a Ray cluster
of this machine's cores, started for the sweep and stopped after it).

Each task is :func:`hil.sweep.seeds.run_seed` with one CPU (the bench and its cf-sitl), so a cluster
runs as many seeds at once as it has CPUs; ``jobs`` caps the tasks in flight. Every node of a cluster
needs the bench installed as on this machine (``make setup``, cf-sitl built): a task imports ``hil``
and starts the node's own cf-sitl; a scenario given as a path, a ``--budget-dir`` and a ``--sitl-binary``
must be at the same absolute path on every node (scenario names resolve on each node's checkout).
On a cluster a task returns its recording's bytes (the node's file
is deleted); on ``--ray local`` it returns the path, on this machine's file system.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import ray
from ray.exceptions import RayError

from hil.sweep.seeds import LOCAL_RAY, SeedTask, run_seed
from hil.sweep.stats import SeedRun

LOCAL_OBJECT_STORE_BYTES = 200 * 1024 * 1024
"""The local cluster's object store: tasks return metrics and paths, a few kB each (Ray's default
takes 30 % of the memory)."""


def run_ray(tasks: Sequence[SeedTask], address: str, jobs: int | None,
            done: Callable[[SeedRun], None]) -> str:
    """Run ``tasks`` as Ray tasks on the cluster at ``address`` (or a local one of ``jobs`` CPUs), handing
    each result to ``done`` as it finishes; a task Ray loses is its seed's failure. What ran, for the
    report."""
    if address == LOCAL_RAY:
        ray.init(address="local", num_cpus=jobs, include_dashboard=False,
                 object_store_memory=LOCAL_OBJECT_STORE_BYTES)
    else:
        ray.init(address=address)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 0))
        remote = ray.remote(num_cpus=1)(run_seed)
        todo = list(tasks)
        limit = jobs if jobs is not None else len(todo)
        pending: dict[ray.ObjectRef[SeedRun], SeedTask] = {}
        while todo or pending:
            while todo and len(pending) < limit:
                task = todo.pop(0)
                pending[remote.remote(task)] = task
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                task = pending.pop(ref)
                try:
                    run: SeedRun = ray.get(ref)
                except RayError as error:
                    run = SeedRun(task.variant, task.seed, f"Ray task: {type(error).__name__}: {error}", {})
                done(run)
    finally:
        ray.shutdown()
    where = "a local Ray cluster" if address == LOCAL_RAY else f"the Ray cluster at {address}"
    return f"{where} of {cpus} CPUs"


__all__ = ["run_ray"]
