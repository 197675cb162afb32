"""What a campaign costs besides its runs: Dask's housekeeping on the embedded cluster, the
index rewrites in the parent while runs stream in, the imports a worker pays for its first run.

On a machine with as many cores as workers every CPU second of the parent or of a worker's
event loop is taken from a run, so these are measured in CPU seconds (not wall time, which
depends on what else the machine runs).
"""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys
import threading
import time

import dask
import pytest

from tireroad import jobs
from tireroad.jobs import campaign
from tireroad.jobs.campaign import CampaignCluster, make_plan, read_index, run_campaign

IDLE_S = 3.0                 # s of an idle cluster measured
# Dask's defaults cost the parent (scheduler, nannies, client) about 0.04 CPU s per s and a
# worker's event loop about 0.03 (a stack sample of the task every 10 ms, system and GIL
# monitors, a tick every 20 ms, memory checks every 100 ms); the embedded settings < 0.01.
MAX_PARENT_IDLE_SHARE = 0.02
MAX_WORKER_IDLE_SHARE = 0.012


def _main_thread_cpu() -> float:
    """CPU s (user + system) of this process's main thread: a Dask worker's event loop."""
    tid = threading.main_thread().native_id
    with open(f"/proc/self/task/{tid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _worker_settings() -> dict:
    return {k: dask.config.get(k) for k in campaign.EMBEDDED_CONFIG}


def _worker_start() -> dict:
    """What a worker process had done before its first task: its CPU s, modules imported."""
    t = os.times()
    return {"cpu_s": t.user + t.system,
            "modules": [m for m in campaign.WORKER_PRELOAD if m in sys.modules]}


@pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(),
                    reason="no fork server on this platform: workers are spawned")
def test_embedded_workers_start_with_the_jobs_modules_imported():
    """Forked from the fork server that imported them once: a spawned worker spends about
    0.7 CPU s importing Dask alone, and its first run about 1.3 s more importing the rest."""
    with CampaignCluster(None, 2) as client:
        starts = client.run(_worker_start)
    assert len(starts) == 2
    for s in starts.values():
        assert s["modules"] == list(campaign.WORKER_PRELOAD)
        assert 0.0 < s["cpu_s"] < 0.3, s["cpu_s"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_embedded_cluster_housekeeping_costs_little_cpu():
    with CampaignCluster(None, 2) as client:
        settings = client.run(_worker_settings)
        assert len(settings) == 2
        for s in settings.values():          # the workers run with the embedded settings
            assert s == campaign.EMBEDDED_CONFIG
        time.sleep(1.0)                      # start-up settled
        w0, p0, t0 = client.run(_main_thread_cpu), time.process_time(), time.perf_counter()
        time.sleep(IDLE_S)
        w1, p1, t1 = client.run(_main_thread_cpu), time.process_time(), time.perf_counter()
    elapsed = t1 - t0
    parent_share = (p1 - p0) / elapsed
    worker_shares = [(w1[a] - w0[a]) / elapsed for a in w1]
    assert 0.0 <= parent_share < MAX_PARENT_IDLE_SHARE, parent_share
    assert all(0.0 <= s < MAX_WORKER_IDLE_SHARE for s in worker_shares), worker_shares


def _quick_job(params, out_dir):
    """A stand-in job: writes one file, takes about 20 ms."""
    time.sleep(0.02)
    (out_dir / "out.txt").write_text(f"{params['i']}\n", encoding="utf-8")
    return {"value": float(params["i"])}


def test_index_rewrites_take_a_bounded_share_of_the_parent(tmp_path, monkeypatch):
    """A rewrite that costs c CPU s is followed by none for c / INDEX_WRITE_SHARE s (the index
    grows with the runs: at thousands of runs each rewrite takes a sizeable fraction of a
    second); the final index is complete all the same."""
    from distributed import Client, LocalCluster

    burn, share = 0.03, campaign.INDEX_WRITE_SHARE      # CPU s added to every rewrite
    monkeypatch.setitem(jobs.JOBS, "quick", _quick_job)
    monkeypatch.setattr(campaign, "INDEX_WRITE_INTERVAL", 0.05)
    starts, real_write = [], campaign.write_index

    def costly_write(*args, **kwargs):
        starts.append(time.perf_counter())
        c0 = time.thread_time()
        while time.thread_time() - c0 < burn:
            pass
        return real_write(*args, **kwargs)

    monkeypatch.setattr(campaign, "write_index", costly_write)
    n_runs = 60
    plan = make_plan({"campaign": {"job": "quick"}, "axes": {"i": list(range(n_runs))}})
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        result = run_campaign(plan, tmp_path, client=client, progress=False)
    assert result.count("done") == n_runs
    interim = starts[:-1]                    # the last is the final write after the stream
    gaps = [b - a for a, b in zip(interim, interim[1:])]
    assert len(interim) >= 1
    assert all(g >= 0.9 * burn / share for g in gaps), gaps
    assert len(interim) <= result.stream_s / (burn / share) + 1
    rows = read_index(tmp_path / "index.csv")
    assert [r["status"] for r in rows] == ["done"] * n_runs
    assert [float(r["value"]) for r in rows] == [float(i) for i in range(n_runs)]


SCIPY_HEAVY = ("scipy.interpolate", "scipy.spatial")


def _heavy_scipy_after_loading(*roads: str) -> list[str]:
    code = ("import sys; from tireroad.data import resolve_road; from tireroad.roads import load_road\n"
            f"for r in {list(roads)!r}: load_road(resolve_road(r))\n"
            f"print(','.join(m for m in {SCIPY_HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return [m for m in out.stdout.strip().split(",") if m]


def test_reading_a_road_imports_no_scipy_unless_it_is_a_spline_road():
    """Every process that reads a road imports every road module (their readers register);
    scipy.interpolate and scipy.spatial (about 0.4 s of CPU) only come with a spline road (a
    mesh file may bring scipy.spatial through its reader library)."""
    assert _heavy_scipy_after_loading("cleat", "pothole_2d", "cobblestone.crg") == []
    assert _heavy_scipy_after_loading("spline_s_curve") == list(SCIPY_HEAVY)
