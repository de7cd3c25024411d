"""Sweeps of many scenes on Ray: one task per scene (or per chunk of a large scene's
grasps), retried when its worker dies, the reports returned in the order of the
scenes (each the `sweep --json` document, as `postgrasp.sweep` gives it).

    from postgrasp.distributed import sweep_many
    reports = sweep_many(["a.toml", "b.toml"], address=None)  # None: a local Ray
    reports = sweep_many(["big.toml"], chunk=2000)            # 2,000 grasps a task

For job schedulers without Ray (Slurm arrays, Kubernetes Indexed Jobs) use
`postgrasp sweep --manifest FILE --shard I/N --out-dir DIR` instead.
"""
import re

import postgrasp

__all__ = ["sweep_many", "merge_chunks"]


def _sweep_one(scene, backend, no_timing, before, grasps=None):
    if before is not None:
        before(scene)
    return postgrasp.sweep(scene, backend=backend, no_timing=no_timing, grasps=grasps)


def _count(scene):
    return postgrasp.grasp_count(scene)


_MOVES = re.compile(r"a body point (?:of a collision-free grasp )?moves ([0-9.]+) m between samples")
_ALL_FAILED = "sampling: every grasp failed IK"


def merge_chunks(chunks):
    """One report from the reports of consecutive grasp chunks of one scene (each from
    `postgrasp.sweep(scene, grasps=(start, stop))`), as the whole scene's sweep gives
    it: grasps in order, the ranking by cost (ties by number) and the best; the
    scene's warnings once each, then "every grasp failed" only when every chunk says
    it, then the sampling rule's warning of the chunk whose body point moves most (the
    whole scene's); timing summed.
    Returns None when the chunks were sampled differently (a chunk resampled): then
    only a sweep of the whole scene is the whole scene's answer."""
    if len({c["samples"] for c in chunks}) != 1:
        return None
    out = dict(chunks[0])
    out["grasps"] = [g for c in chunks for g in c["grasps"]]
    cost = {g["index"]: g["cost"] for g in out["grasps"]}
    out["ranking"] = sorted((i for c in chunks for i in c["ranking"]), key=lambda i: (cost[i], i))
    out["best"] = out["ranking"][0] if out["ranking"] else None
    warnings, moves = [], None
    for c in chunks:
        for w in c["warnings"]:
            m = _MOVES.search(w)
            if m:
                if moves is None or float(m.group(1)) > moves[0]:
                    moves = (float(m.group(1)), w)
            elif w.startswith(_ALL_FAILED):
                pass
            elif w not in warnings:
                warnings.append(w)
    failed = [w for w in chunks[0]["warnings"] if w.startswith(_ALL_FAILED)]
    if failed and all(any(w.startswith(_ALL_FAILED) for w in c["warnings"]) for c in chunks):
        warnings.append(failed[0])
    if moves is not None:
        warnings.append(moves[1])
    out["warnings"] = warnings
    timing = {}
    for c in chunks:
        for k, v in c.get("timing", {}).items():
            timing[k] = timing.get(k, 0.0) + v
    out["timing"] = timing
    return out


def sweep_many(scene_paths, address=None, backend="cpu", no_timing=False, max_retries=3,
               num_cpus=None, before=None, chunk=None):
    """Sweep every scene as Ray tasks and return the reports in order.

    `address`: a running Ray cluster ("auto", "ray://host:10001"), or None to start a
    local one (stopped again when done; `num_cpus` caps it). A task whose worker
    dies (killed, out of memory, preempted) is retried up to `max_retries` times; an
    error in a scene (a ValueError naming the file) is raised, not retried.
    `chunk=K`: a scene of more than K grasps is split into tasks of K grasps each, whose
    reports are merged into the scene's (`merge_chunks`: the same grasps, ranking and
    best as one sweep); a scene whose chunks were sampled differently (`[sampling]
    resample` refined some) is swept again whole. `before(scene)` runs in the worker
    before each sweep (for tests and logging).
    """
    import ray

    if chunk is not None and (not isinstance(chunk, int) or chunk < 1):
        raise ValueError(f"chunk {chunk!r}: give a number of grasps >= 1, or None")
    started = False
    if not ray.is_initialized():
        ray.init(address=address, num_cpus=num_cpus, include_dashboard=False,
                 log_to_driver=False, configure_logging=False)
        started = True
    try:
        task = ray.remote(max_retries=max_retries, retry_exceptions=False)(_sweep_one)
        scenes = [str(p) for p in scene_paths]
        if chunk is None:
            return ray.get([task.remote(p, backend, no_timing, before) for p in scenes])
        counter = ray.remote(max_retries=max_retries, retry_exceptions=False)(_count)
        counts = ray.get([counter.remote(p) for p in scenes])
        refs = []
        for p, n in zip(scenes, counts):
            if n <= chunk:
                refs.append([task.remote(p, backend, no_timing, before)])
            else:
                refs.append([task.remote(p, backend, no_timing, before, (a, min(a + chunk, n)))
                             for a in range(0, n, chunk)])
        reports = []
        for p, parts in zip(scenes, refs):
            got = ray.get(parts)
            merged = got[0] if len(got) == 1 else merge_chunks(got)
            if merged is None:
                merged = ray.get(task.remote(p, backend, no_timing, before))
            reports.append(merged)
        return reports
    finally:
        if started:
            ray.shutdown()
