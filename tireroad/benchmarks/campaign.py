"""Bench rows of campaigns: throughput with 1 and 2 workers and the overhead per run.

The runs are the contact-method comparison on the tire rig (one-point contact) over
0.8 m across the cleat at 10..40 km/h, each a real job (the rig in the worker's process,
two PNGs, CSVs). Each worker count runs the same plan into a fresh folder on a fresh
embedded LocalCluster. Rows:

- cluster start-up (s): LocalCluster of N worker processes until the first task can run
  (the 1-worker cluster, the first in the process, also starts the fork server that imports
  the jobs' modules for every worker: `tireroad.jobs.campaign.worker_start_method`);
- throughput (runs/min): runs / (wall time from first submit to last result);
- campaign overhead per run (s): with 1 worker, (stream time - sum of the runs' own wall
  times) / runs — submit, scheduling, output hashing, marker, result transfer;
- throughput 2 workers / 1 worker (x): the scaling, goal >= 1.8 on 2 cores;
- Dask round trip per no-op task (ms): 200 trivial tasks through submit/as_completed.

These are wall clock on this machine at its load at the time (other processes share the
cores). Beside them, CPU seconds, which that load changes little:

- worker CPU per run (s): the worker processes' CPU time over the campaign / runs (the
  runs, the workers' event loops, each worker's imports and kernel loading on its first run);
- parent CPU per s of stream (s/s): the campaign process (client, scheduler, nannies) while
  the runs stream in; on 2 cores with 2 workers it is taken from the runs;
- throughput 2 workers / 1 worker implied by CPU seconds (x): T1 / T2 on an otherwise idle
  machine with one core per worker, T1 = the one worker's CPU (the parent has the other
  core), T2 = max(the busier worker's CPU, (both workers' + the parent's CPU) / 2).
"""

from __future__ import annotations

import os
import tempfile
import time

from tireroad.jobs.campaign import CampaignCluster, make_plan, run_campaign


SCALING_GOAL = 1.8              # runs/min on 2 workers over 1, on a 2-core machine


def _plan(n_runs: int):
    speeds = [10.0 + 30.0 * i / max(1, n_runs - 1) for i in range(n_runs)]
    return make_plan({"campaign": {"job": "comparison", "title": "bench"},
                      "fixed": {"mode": "rig", "road": "cleat", "methods": "one_point",
                                "start_s": 29.5, "distance_m": 0.8, "workers": 1},
                      "axes": {"speed_kmh": speeds}})


def _noop():
    return os.getpid()


def _round_trip_ms(n_workers: int, n_tasks: int = 200) -> float:
    import dask
    from distributed import Client, LocalCluster, as_completed

    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=50)
    client = Client(cluster)
    try:
        client.submit(_noop, pure=False).result()          # warm
        t0 = time.perf_counter()
        futures = [client.submit(_noop, pure=False) for _ in range(n_tasks)]
        for f in as_completed(futures):
            f.result()
        return (time.perf_counter() - t0) / n_tasks * 1e3
    finally:
        client.close()
        cluster.close()


def _workers_cpu(client) -> dict[str, float]:
    """CPU s (user + system) of each worker process so far, by worker address."""
    return {a: t[0] + t[1] for a, t in client.run(os.times).items()}


def _campaign(plan, workers: int):
    """Run ``plan`` on a fresh embedded cluster of ``workers``: (result, start-up s, CPU s of
    each worker over the campaign)."""
    t0 = time.perf_counter()
    with CampaignCluster(None, workers) as client, \
            tempfile.TemporaryDirectory(prefix="tireroad-bench-campaign-") as tmp:
        before = _workers_cpu(client)
        start_s = time.perf_counter() - t0
        result = run_campaign(plan, tmp, client=client, progress=False)
        after = _workers_cpu(client)
    return result, start_s, [after[a] - before[a] for a in after]


def run(quick: bool = False) -> list[dict]:
    n_runs = 4 if quick else 8
    plan = _plan(n_runs)
    rows = []
    throughput, worker_cpu, parent_cpu = {}, {}, {}
    for workers in (1, 2):
        r, start_s, worker_cpu[workers] = _campaign(plan, workers)
        parent_cpu[workers] = r.stream_cpu_s
        done = r.count("done")
        note = f"{done}/{n_runs} rig runs done (comparison, one_point, 0.8 m over the cleat)"
        rows.append({"case": f"cluster start-up, {workers} worker(s)", "value": start_s,
                     "unit": "s", "note": "embedded LocalCluster, processes" + (
                         "; starts the fork server (its imports, once per process)" if workers == 1
                         else "; forked from the running fork server")})
        throughput[workers] = 60.0 * done / r.stream_s if r.stream_s else float("nan")
        rows.append({"case": f"throughput, {workers} worker(s)", "value": throughput[workers],
                     "unit": "runs/min", "note": note + "; start-up excluded"})
        run_walls = sum(rec.get("wall_s") or 0.0 for rec in r.records.values())
        rows.append({"case": f"mean run wall time, {workers} worker(s)", "value": run_walls / n_runs,
                     "unit": "s", "note": "inside the job (as the worker measured it)"})
        if workers == 1:
            rows.append({"case": "campaign overhead per run, 1 worker",
                         "value": (r.stream_s - run_walls) / n_runs, "unit": "s",
                         "note": "stream time minus the runs' own wall times, per run"})
        rows.append({"case": f"worker CPU per run, {workers} worker(s)",
                     "value": sum(worker_cpu[workers]) / n_runs, "unit": "s",
                     "note": "worker processes' CPU / runs (each worker's first-run imports included)"})
        rows.append({"case": f"parent CPU per s of stream, {workers} worker(s)",
                     "value": r.stream_cpu_s / r.stream_s if r.stream_s else float("nan"),
                     "unit": "s/s", "note": "client, scheduler and nannies while runs stream in"})
    ratio = throughput[2] / throughput[1]
    rows.append({"case": "throughput 2 workers / 1 worker", "value": ratio, "unit": "x",
                 "note": f"goal >= {SCALING_GOAL:g} on 2 cores: {'met' if ratio >= SCALING_GOAL else 'NOT met'} "
                         f"({os.cpu_count()} cores here, shared; load average {os.getloadavg()[0]:.1f})"})
    t1 = sum(worker_cpu[1])
    t2 = max(max(worker_cpu[2]), 0.5 * (sum(worker_cpu[2]) + parent_cpu[2]))
    implied = t1 / t2 if t2 > 0 else float("nan")
    rows.append({"case": "throughput 2 workers / 1 worker implied by CPU seconds", "value": implied,
                 "unit": "x", "note": f"goal >= {SCALING_GOAL:g}: {'met' if implied >= SCALING_GOAL else 'NOT met'}"
                         "; an idle machine, one core per worker (see the module docstring)"})
    rows.append({"case": "Dask round trip per no-op task, 1 worker", "value": _round_trip_ms(1),
                 "unit": "ms", "note": "200 tasks, submit + as_completed"})
    return rows
