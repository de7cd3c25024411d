"""Sweeps of many scenes on Ray: one task per scene, retried when its worker dies,
the reports returned in the order of the scenes (each the `sweep --json` document,
as `postgrasp.sweep` gives it).

    from postgrasp.distributed import sweep_many
    reports = sweep_many(["a.toml", "b.toml"], address=None)  # None: a local Ray

For job schedulers without Ray (Slurm arrays, Kubernetes Indexed Jobs) use
`postgrasp sweep --manifest FILE --shard I/N --out-dir DIR` instead.
"""
import postgrasp

__all__ = ["sweep_many"]


def _sweep_one(scene, backend, no_timing, before):
    if before is not None:
        before(scene)
    return postgrasp.sweep(scene, backend=backend, no_timing=no_timing)


def sweep_many(scene_paths, address=None, backend="cpu", no_timing=False, max_retries=3,
               num_cpus=None, before=None):
    """Sweep every scene as a Ray task and return the reports in order.

    `address`: a running Ray cluster ("auto", "ray://host:10001"), or None to start a
    local one (stopped again when done; `num_cpus` caps it). A task whose worker
    dies (killed, out of memory, preempted) is retried up to `max_retries` times; an
    error in a scene (a ValueError naming the file) is raised, not retried.
    `before(scene)` runs in the worker before each sweep (for tests and logging).
    """
    import ray

    started = False
    if not ray.is_initialized():
        ray.init(address=address, num_cpus=num_cpus, include_dashboard=False,
                 log_to_driver=False, configure_logging=False)
        started = True
    try:
        task = ray.remote(max_retries=max_retries, retry_exceptions=False)(_sweep_one)
        refs = [task.remote(str(p), backend, no_timing, before) for p in scene_paths]
        return ray.get(refs)
    finally:
        if started:
            ray.shutdown()
