"""Campaigns: a matrix of durability or comparison runs, run on Dask (`tireroad campaign`).

A *plan* (TOML) names a job of :data:`tireroad.jobs.JOBS`, the parameters every run
shares and the *axes* of the matrix; every combination of axis values is one *run*::

    [campaign]
    job = "comparison"                      # a name in tireroad.jobs.JOBS
    title = "Cleat and pothole, rig"        # optional, for the index and plots
    run_name = "{road}-{speed_kmh}kmh-{methods}"   # optional; default: axis labels joined by '-'

    [fixed]                                 # parameters of every run (the job's names)
    mode = "rig"
    distance_m = 3.0

    [axes]                                  # the matrix: every combination is a run
    road = ["cleat", "pothole"]             # a job parameter name, or an alias (roads, speed, contact ...)
    speed_kmh = [10, 20]
    methods = ["one_point", "enveloping"]

    [plots]                                 # optional: the comparison plots across the matrix
    x = "speed_kmh"                         # default: the first numeric axis
    group = "methods"                       # one line per value; default: the contact axis
    metrics = ["*peak_Fz_N"]                # index columns (fnmatch patterns); default: peaks

Everything is checked before anything runs (:func:`load_plan`): an unknown job, table,
axis or parameter, an empty axis, a duplicate run name, and every run's parameters by
the job's own checker (so an unknown road fails here, not on a worker).

Running (:func:`run_campaign`): each run is one Dask task on a worker process
(``threads_per_worker=1``) writing its own folder ``runs/<name>/``; by default on an
embedded :class:`distributed.LocalCluster` of ``workers`` processes on this machine,
or on an existing cluster given its scheduler address (the output folder must then be
on a filesystem the workers share, and the workers must have tireroad installed: both
are checked before anything is submitted). Workers with Dask's defaults do (daemonic
processes, several threads): a run is the unit of parallelism, and a comparison run does
its methods one after another in the worker's process (`tireroad.jobs.comparison.methods_inline`).
The embedded cluster is set for runs that each keep a worker busy (:data:`EMBEDDED_CONFIG`:
Dask's profiler, monitors and health checks made rare, no dashboard) and starts its
workers from a fork server that has imported the jobs' modules once (:data:`WORKER_PRELOAD`):
on a machine with as many cores as workers, whatever the parent process or a worker's
event loop spends is taken from the runs.
Results stream back as runs finish, with a progress bar; ``index.csv`` and
``summary.json`` list every run with its status, wall time and headline numbers
(rewritten while runs stream in, at intervals of :data:`INDEX_WRITE_INTERVAL` s or more,
so that the rewrites, which grow with the runs, take at most :data:`INDEX_WRITE_SHARE` of the
parent's time);
``plots/`` holds the comparison plots; ``report.md`` shows them, with the runs' suspect results (the jobs' plausibility monitor, `tireroad.vehicle.monitor`).

Restart and faults
------------------
A run is written into a hidden staging folder and moved into ``runs/<name>/`` when it
ends, with ``campaign_run.json`` (:data:`RUN_MARKER`): its status, the *fingerprint*
(SHA-256 of the job name, the checked parameters and the content of every input file
they name) and the SHA-256 of every output file. Running the same plan into the same
folder again reuses a run whose marker says ``done``, whose fingerprint matches and
whose files all hash as recorded; every other run (failed, missing, changed
parameters or input files, damaged outputs) runs again. Run folders of runs no longer
in the plan are left alone (and are not in the index). One invocation per folder at a
time: a second one started on the same folder meanwhile would run the same runs again.

- A run that raises is recorded ``failed`` with its error and traceback (the staged
  folder is kept for inspection); the campaign goes on; failures are not retried
  (the jobs are deterministic: they would fail again).
- A worker process that dies (killed, out of memory, a crash in PyBullet) loses only
  the run it was doing: the runner submits at most one run per worker thread at a time
  (the rest wait on the client), and the scheduler gives the lost run to another worker. On the embedded cluster a run is
  retried once (``allowed-failures = 1``): a run whose worker dies twice is recorded
  ``failed`` ("KilledWorker") and the next invocation runs it again. On an existing
  cluster its own ``distributed.scheduler.allowed-failures`` applies (Dask: 3).
- Interrupting the command (Ctrl-C) writes the index of what finished; the next
  invocation goes on from there.

Determinism: a run's outputs depend only on its parameters; the runner adds none
(no seeds, no worker names in the job's inputs): the jobs have no random inputs.
The wall times (index, ``timing`` of the jobs' summaries) are the only figures that
differ between two runs of the same parameters.
"""

from __future__ import annotations

import csv
import datetime
import fnmatch
import hashlib
import itertools
import json
import math
import os
import re
import shutil
import socket
import time
import tomllib
import traceback
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from tireroad.errors import CampaignError, TireRoadError
from tireroad.formats.jsonfile import json_default
from tireroad.formats.tomlfile import decode_error_line, line_of

RUN_MARKER = "campaign_run.json"     # in each run folder: status, fingerprint, output hashes
RUNS_DIR = "runs"                    # runs/<name>/ under the campaign folder
PLOTS_DIR = "plots"
PLAN_TABLES = {"campaign": ("job", "title", "run_name"), "fixed": None, "axes": None,
               "plots": ("x", "group", "metrics")}
# Friendly axis names: the first candidate that is a parameter of the job is the one set.
AXIS_ALIASES = {
    "road": ("road", "roads"), "roads": ("roads", "road"),
    "speed": ("speed_kmh", "speeds_kmh"), "speeds": ("speeds_kmh", "speed_kmh"),
    "speed_kmh": ("speed_kmh", "speeds_kmh"), "speeds_kmh": ("speeds_kmh", "speed_kmh"),
    "contact": ("contact", "methods"), "contacts": ("contact", "methods"),
    "method": ("methods", "contact"), "methods": ("methods", "contact"),
    "vehicles": ("vehicle",), "tires": ("tire",),
}
CONTACT_PARAMS = ("contact", "methods")      # the default line grouping of the plots
DEFAULT_METRIC_PATTERNS = ("*peak*", "*max_Fz*")
MAX_DEFAULT_METRICS = 8              # plots made when the plan names no metrics
MAX_PANELS = 12                      # sub-plots per figure (combinations of the other axes)
PLOT_DPI = 100
PLOT_WIDTH_PX = 1200                 # width of a campaign plot at least, px
INDEX_WRITE_INTERVAL = 2.0           # s between rewrites of index.csv while runs stream in, at least
INDEX_WRITE_SHARE = 0.05             # of the parent's time, at most, spent rewriting it meanwhile
EMBEDDED_ALLOWED_FAILURES = 1        # worker deaths a run survives on the embedded cluster
# The embedded cluster's Dask settings. Its workers run one long task each and nobody
# watches a dashboard, so Dask's periodic housekeeping is made rare: the statistical
# profiler (a stack sample of the running task every 10 ms), the system and GIL monitors,
# the event-loop health tick and the memory checks. Left at Dask's defaults they cost the
# parent (scheduler, nannies) about 0.04 CPU s per s and every worker about 0.03, taken
# from the runs on a machine with as many cores as workers; set so, below 0.01 together.
EMBEDDED_CONFIG = {"distributed.scheduler.worker-saturation": 1.0,
                   "distributed.scheduler.allowed-failures": EMBEDDED_ALLOWED_FAILURES,
                   "distributed.scheduler.work-stealing": False,  # one run per worker: nothing to steal
                   "distributed.worker.profile.enabled": False,
                   "distributed.admin.system-monitor.interval": "2s",
                   "distributed.admin.system-monitor.gil.enabled": False,
                   "distributed.admin.tick.interval": "1s",
                   "distributed.worker.memory.monitor-interval": "1s"}
# Imported once by the embedded cluster's fork server, before it forks the worker processes
# (`worker_start_method`): each worker starts with them instead of importing them for its
# first run (about 1.5 CPU s a worker: Dask, numba and what it imports when it loads its first
# kernel, matplotlib and its fonts, PyBullet, the jobs). A name that does not import is skipped.
WORKER_PRELOAD = ("distributed", "numpy", "tireroad.jobs.campaign", "tireroad.jobs.plots",
                  "tireroad.vehicle.rig", "tireroad.vehicle.simulation",
                  "tireroad.roads.adams2d", "tireroad.roads.crg", "tireroad.roads.grid",
                  "tireroad.roads.mesh", "tireroad.roads.shell", "tireroad.roads.spline",
                  "numba.np.arraymath", "numba.core.inline_closurecall", "scipy.linalg",
                  "matplotlib.backends.backend_agg", "pybullet")
HASH_CHUNK = 1 << 20                 # bytes read at a time when hashing a file
LABEL_UNSAFE = re.compile(r"[^A-Za-z0-9._+=-]+")


# ============================================================================ the job registry

@dataclass(frozen=True)
class JobInterface:
    """What the campaign needs of a job: the function, its parameter names, its checker."""

    name: str
    run: Callable                    # fn(params, out_dir) -> dict of headline numbers
    parameters: tuple[str, ...]      # accepted parameter names
    check: Callable | None           # fn(params) -> checked params (raises TireRoadError)


def job_interface(name: str) -> JobInterface:
    """The job ``name`` of :data:`tireroad.jobs.JOBS`, with its parameter names and checker.

    The parameter names come from ``tireroad.jobs.params.<NAME>_DEFAULTS`` and the checker
    from ``tireroad.jobs.params.<name>_params`` (the jobs module's convention).
    """
    from tireroad import jobs
    from tireroad.jobs import params

    registry = getattr(jobs, "JOBS", None)
    if not isinstance(registry, Mapping):
        raise CampaignError("tireroad.jobs has no JOBS registry in this build", key="[campaign] job")
    if name not in registry:
        raise CampaignError(f"unknown job {name!r}; expected one of " + ", ".join(sorted(registry)),
                            key="[campaign] job")
    defaults = getattr(params, f"{name.upper()}_DEFAULTS", None)
    check = getattr(params, f"{name}_params", None)
    return JobInterface(name, registry[name], tuple(defaults) if isinstance(defaults, Mapping) else (),
                        check if callable(check) else None)


# ============================================================================ the plan

@dataclass(frozen=True)
class Run:
    """One cell of the matrix.

    Attributes
    ----------
    name : str
        Folder name under ``runs/``, unique in the plan.
    axes : dict
        Axis (job parameter) name -> this run's value, in the plan's axis order.
    params : dict
        Everything given to the job: the fixed parameters and the axis values, with file
        names relative to the plan's folder made absolute.
    fingerprint : str
        SHA-256 (hex) of the job, the checked parameters and the input files' content.
    """

    name: str
    axes: dict
    params: dict
    fingerprint: str


@dataclass(frozen=True)
class PlotSpec:
    x: str | None                    # axis along the abscissa
    group: str | None                # axis whose values are the lines
    metrics: tuple[str, ...]         # index column names or fnmatch patterns; () = default


@dataclass(frozen=True)
class Plan:
    """A checked campaign plan (see the module docstring for the file format)."""

    job: str
    title: str
    axes: dict                       # job parameter name -> list of values
    fixed: dict
    runs: tuple[Run, ...]
    plots: PlotSpec
    source: Path | None = None
    text: str = ""

    def run(self, name: str) -> Run:
        for r in self.runs:
            if r.name == name:
                return r
        raise KeyError(name)


class _PlanErrors:
    """Builds CampaignErrors that name the plan file, the line and the key."""

    def __init__(self, source: Path | None, text: str):
        self.source, self.text = source, text

    def __call__(self, message: str, table: str | None = None, key: str | None = None,
                 line: int | None = None) -> CampaignError:
        where = f"[{table}] {key}" if table and key else (f"[{table}]" if table else key)
        if line is None and table:
            line = line_of(self.text, table, key)
        return CampaignError(message, file=self.source, line=line, key=where)


def load_plan(path) -> Plan:
    """Read and check a plan file (TOML); nothing runs.

    Raises
    ------
    CampaignError
        Naming the file, line and key: not TOML, unknown table/key/job/axis/parameter,
        an empty axis, a duplicate run name, or a run's parameters refused by the job.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise CampaignError(f"cannot read the plan: {exc.strerror or exc}", file=path) from None
    except UnicodeDecodeError:
        raise CampaignError("the plan is not UTF-8 text", file=path) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"not valid TOML: {exc}", file=path,
                            line=decode_error_line(exc, text)) from None
    return make_plan(data, source=path, text=text)


def make_plan(data: Mapping, source: Path | None = None, text: str = "") -> Plan:
    """Check a plan given as the mapping its TOML reads to (see :func:`load_plan`).

    Relative file names in parameters are taken relative to ``source``'s folder when a
    file of that name exists there (else they are passed on for the job to resolve:
    shipped road and vehicle names, paths relative to the current folder).
    """
    err = _PlanErrors(source, text)
    for table in data:
        if table not in PLAN_TABLES:
            raise err(f"unknown table or key {table!r}; expected the tables "
                      + ", ".join(f"[{t}]" for t in PLAN_TABLES), line=line_of(text, table)
                      or line_of(text, None, table), key=table)
    tables = {}
    for table, allowed in PLAN_TABLES.items():
        value = data.get(table, {})
        if not isinstance(value, Mapping):
            raise err(f"expected a table [{table}], got {type(value).__name__}", key=table)
        if allowed is not None:
            for key in value:
                if key not in allowed:
                    raise err(f"unknown key {key!r}; expected " + ", ".join(allowed), table, key)
        tables[table] = dict(value)
    camp = tables["campaign"]
    if "job" not in camp:
        raise err("no job named; expected job = one of the tireroad jobs (durability, comparison)",
                  "campaign", line=line_of(text, "campaign"))
    try:
        job = job_interface(str(camp["job"]))
    except CampaignError as exc:
        raise err(exc.message, "campaign", "job") from None
    base = source.resolve().parent if source is not None else None
    fixed = {k: _absolute_files(v, base) for k, v in tables["fixed"].items()}
    for key in fixed:
        if job.parameters and key not in job.parameters:
            raise err(f"unknown parameter of the {job.name} job; expected one of "
                      + ", ".join(job.parameters), "fixed", key)
    axes = _check_axes(tables["axes"], job, fixed, err, base)
    runs = _make_runs(job, axes, fixed, camp.get("run_name"), err)
    plots = _check_plots(tables["plots"], axes, err)
    title = str(camp.get("title") or (source.stem if source is not None else job.name))
    return Plan(job.name, title, axes, fixed, tuple(runs), plots, source, text)


def _absolute_files(value, base: Path | None):
    """``value`` with strings naming a file relative to ``base`` made absolute (lists too)."""
    if isinstance(value, list):
        return [_absolute_files(v, base) for v in value]
    if isinstance(value, str) and base is not None and value.strip() and not Path(value).is_absolute():
        candidate = base / value
        if candidate.is_file():
            return str(candidate.resolve())
    return value


def axis_parameter(axis: str, parameters: Sequence[str]) -> str | None:
    """The job parameter an axis name sets (itself, or per :data:`AXIS_ALIASES`), or None."""
    if axis in parameters:
        return axis
    for candidate in AXIS_ALIASES.get(axis, ()):
        if candidate in parameters:
            return candidate
    return None


def _check_axes(table: Mapping, job: JobInterface, fixed: Mapping, err, base) -> dict:
    if not table:
        raise err("no axes; expected at least one axis: a job parameter with a list of values",
                  "axes")
    axes = {}
    for axis, values in table.items():
        param = axis_parameter(axis, job.parameters) if job.parameters else axis
        if param is None:
            raise err(f"unknown axis: not a parameter of the {job.name} job; expected one of "
                      + ", ".join(job.parameters), "axes", axis)
        if param in axes:
            raise err(f"axis sets {param!r}, which another axis sets already", "axes", axis)
        if param in fixed:
            raise err(f"{param!r} is both an axis and a fixed parameter; keep one", "axes", axis)
        if not isinstance(values, list):
            raise err(f"expected a list of values (a single value belongs in [fixed]), got "
                      f"{values!r}", "axes", axis)
        if not values:
            raise err("empty axis: expected at least one value", "axes", axis)
        axes[param] = [_absolute_files(v, base) for v in values]
    return axes


def value_label(value) -> str:
    """A short, file-name-safe label of an axis value: a file's stem, a number in %g."""
    if isinstance(value, bool):
        text = str(value).lower()
    elif isinstance(value, float):
        text = f"{value:g}"
    elif isinstance(value, (list, tuple)):
        text = "+".join(value_label(v) for v in value)
    elif isinstance(value, Mapping):
        text = "+".join(f"{k}={value_label(v)}" for k, v in value.items())
    else:
        text = str(value)
        if "/" in text or "\\" in text or Path(text).suffix:
            text = Path(text.replace("\\", "/")).stem or text
    return LABEL_UNSAFE.sub("_", text).strip("._") or "_"


def run_name(axes: Mapping, template: str | None = None) -> str:
    """The folder name of a run: ``template`` filled with the axis labels, or the labels
    joined by '-'. Template fields are the axes' parameter names or their aliases
    (:data:`AXIS_ALIASES`: ``{speed}`` for the axis ``speed_kmh``)."""
    labels = {k: value_label(v) for k, v in axes.items()}
    if template is None:
        return "-".join(labels.values())
    fields = dict(labels)
    for alias in AXIS_ALIASES:
        param = axis_parameter(alias, list(axes))
        if param is not None:
            fields.setdefault(alias, labels[param])
    name = template.format_map(fields)
    return LABEL_UNSAFE.sub("_", name).strip("._") or "_"


def _make_runs(job: JobInterface, axes: Mapping, fixed: Mapping, template, err) -> list[Run]:
    if template is not None:
        if not isinstance(template, str):
            raise err("expected a string such as \"{road}-{speed_kmh}\"", "campaign", "run_name")
        known = set(axes) | {a for a in AXIS_ALIASES if axis_parameter(a, list(axes))}
        for field_name in re.findall(r"{([^{}:!]*)", template):
            if field_name not in known:
                raise err(f"{{{field_name}}} is not an axis; expected fields among "
                          + ", ".join("{" + a + "}" for a in axes), "campaign", "run_name")
    runs, seen = [], {}
    for combo in itertools.product(*axes.values()):
        cell = dict(zip(axes, combo))
        name = run_name(cell, template)
        if name in seen:
            raise err(f"duplicate run name {name!r}: the runs {_cell_text(seen[name])} and "
                      f"{_cell_text(cell)} get the same folder; set [campaign] run_name or use "
                      "distinct values", "campaign" if template else "axes",
                      "run_name" if template else None)
        seen[name] = cell
        params = {**fixed, **cell}
        try:
            checked = job.check(params) if job.check is not None else params
        except TireRoadError as exc:
            key = exc.key if exc.key else None
            table = "axes" if key in axes else ("fixed" if key in fixed else None)
            raise err(f"run {name!r}: {exc.message}", table, key) from None
        runs.append(Run(name, cell, params, fingerprint(job.name, checked)))
    return runs


def _cell_text(cell: Mapping) -> str:
    return "(" + ", ".join(f"{k}={v!r}" for k, v in cell.items()) + ")"


def _check_plots(table: Mapping, axes: Mapping, err) -> PlotSpec:
    spec = {}
    for key in ("x", "group"):
        value = table.get(key)
        if value is not None:
            param = axis_parameter(value, list(axes))
            if param is None:
                raise err(f"{value!r} is not an axis; expected one of " + ", ".join(axes),
                          "plots", key)
            value = param
        spec[key] = value
    metrics = table.get("metrics", [])
    if isinstance(metrics, str):
        metrics = [metrics]
    if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
        raise err("expected a list of index column names or patterns", "plots", "metrics")
    return PlotSpec(spec["x"], spec["group"], tuple(metrics))


# ============================================================================ fingerprints

def file_digest(path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(HASH_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()


def _content_addressed(value):
    """``value`` with every string that names an existing file replaced by its SHA-256."""
    if isinstance(value, Mapping):
        return {str(k): _content_addressed(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_content_addressed(v) for v in value]
    if isinstance(value, (str, os.PathLike)) and str(value).strip():
        try:
            if Path(value).is_file():
                return {"file_sha256": file_digest(value)}
        except OSError:
            pass
        return str(value)
    return value


def fingerprint(job: str, checked_params: Mapping) -> str:
    """SHA-256 (hex) of the job name, the checked parameters and their input files' content.

    File paths enter by content, so moving the project or spelling a road by its
    shipped name or by its path gives the same fingerprint; editing a road file changes it.
    Files read indirectly (the tires a vehicle file names) do not enter.
    """
    canonical = json.dumps({"job": job, "params": _content_addressed(checked_params)},
                           sort_keys=True, separators=(",", ":"), default=json_default)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def _jsonable(value):
    """A plain-JSON copy (numpy numbers to float, NaN/inf to None, tuples to lists)."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return _jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def output_digests(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` (relative POSIX paths), the marker excluded."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name != RUN_MARKER:
            out[p.relative_to(folder).as_posix()] = file_digest(p)
    return out


def read_marker(run_dir: Path) -> dict | None:
    try:
        return json.loads((Path(run_dir) / RUN_MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def verify_run(run_dir: Path, expected_fingerprint: str) -> dict | None:
    """The marker of a finished run whose outputs still verify, else None.

    Verified: the marker says ``done``, its fingerprint is ``expected_fingerprint``, and
    every recorded output file exists with the recorded SHA-256.
    """
    marker = read_marker(run_dir)
    if not marker or marker.get("status") != "done" or marker.get("fingerprint") != expected_fingerprint:
        return None
    files = marker.get("files")
    if not isinstance(files, Mapping) or not files:
        return None
    for rel, digest in files.items():
        p = Path(run_dir) / rel
        try:
            if not p.is_file() or file_digest(p) != digest:
                return None
        except OSError:
            return None
    return marker


# ============================================================================ one run (worker side)

def execute_run(job: str, params: Mapping, name: str, fingerprint_: str, runs_dir: str) -> dict:
    """Run one cell of the matrix on a worker; never raises for the job's own errors.

    The job writes into a staging folder ``runs/.<name>.<random>.partial``; when it
    ends (done or failed) the marker is written there and the folder replaces
    ``runs/<name>``, so a run folder is always complete or absent.

    Returns
    -------
    dict
        The marker: ``name, status ("done" | "failed"), fingerprint, job, params,
        headline, error, traceback, wall_s, worker, started, finished, files``.
    """
    runs = Path(runs_dir)
    runs.mkdir(parents=True, exist_ok=True)
    staging = runs / f".{name}.{uuid.uuid4().hex[:12]}.partial"
    staging.mkdir()
    record = {"name": name, "status": "failed", "fingerprint": fingerprint_, "job": job,
              "params": _jsonable(params), "headline": None, "error": None, "traceback": None,
              "worker": f"{socket.gethostname()}:{os.getpid()}", "started": _now()}
    t0 = time.perf_counter()
    try:
        run_job = job_interface(job).run
        record["headline"] = _jsonable(run_job(dict(params), staging))
        record["status"] = "done"
    except Exception as exc:          # recorded, not raised: one run's failure is its own
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc()
    record["wall_s"] = time.perf_counter() - t0
    record["finished"] = _now()
    record["files"] = output_digests(staging)
    if record["status"] == "done" and not record["files"]:
        record["status"], record["error"] = "failed", "the job finished but wrote no files"
    (staging / RUN_MARKER).write_text(json.dumps(record, indent=2, default=json_default),
                                      encoding="utf-8")
    final = runs / name
    if final.exists():
        shutil.rmtree(final)
    os.replace(staging, final)
    return record


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def _worker_check(out_probe: str) -> dict:
    """Run on each worker before submitting: is tireroad importable and the folder visible?"""
    import importlib.util
    return {"tireroad": importlib.util.find_spec("tireroad") is not None,
            "sees_output": os.path.exists(out_probe), "host": socket.gethostname()}


# ============================================================================ the cluster

class CampaignCluster:
    """A Dask client, as a context manager: on an existing scheduler (``scheduler``), on
    ``client`` (left open), or on an embedded LocalCluster of ``workers`` processes with
    :data:`EMBEDDED_CONFIG` (closed on exit), as :func:`run_campaign` runs them."""

    def __init__(self, scheduler: str | None, workers: int | None, client=None):
        self.scheduler, self.workers, self.client, self._own = scheduler, workers, client, []

    def __enter__(self):
        import dask
        from distributed import Client, LocalCluster

        if self.client is not None:
            return self.client
        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise CampaignError(f"cannot reach the Dask scheduler: {exc}",
                                    key="--scheduler " + self.scheduler) from None
            self._own.append(self.client)
            return self.client
        n = int(self.workers or os.cpu_count() or 1)
        # One retry of a run whose worker died; held while the cluster lives.
        config = dask.config.set({**EMBEDDED_CONFIG, **worker_start_method()})
        config.__enter__()
        self._own.append(_ConfigRestore(config))
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=50)
        self._own.append(cluster)
        self.client = Client(cluster)
        self._own.append(self.client)
        return self.client

    def __exit__(self, *exc):
        for thing in reversed(self._own):
            try:
                thing.close()
            except Exception:          # closing after a dead worker may complain; nothing to keep
                pass
        return False


def worker_start_method() -> dict:
    """Dask's setting for how the embedded cluster starts its worker processes: from a fork
    server that has imported :data:`WORKER_PRELOAD` where the platform has one (Linux,
    macOS), else Dask's default (spawn: a fresh interpreter per worker).

    The fork server is a fresh interpreter of its own (started once per process, then
    reused), so nothing of this process is forked: no threads, no PyBullet client, no EGL
    context; it only imports modules. A worker restarted after a crash starts warm too.
    """
    import multiprocessing

    import dask
    from distributed.utils import get_mp_context

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return {}
    setting = {"distributed.worker.multiprocessing-method": "forkserver"}
    with dask.config.set(setting):
        ctx = get_mp_context()         # Dask sets its own preload list on its first call
    ctx.set_forkserver_preload(list(WORKER_PRELOAD))   # read when the server starts
    return setting


class _ConfigRestore:
    def __init__(self, config):
        self.config = config

    def close(self):
        self.config.__exit__(None, None, None)


def check_workers(client, out_dir: Path) -> None:
    """Every worker can import tireroad and sees ``out_dir`` (shared filesystem)."""
    probe = out_dir / f".probe-{uuid.uuid4().hex[:12]}"
    probe.write_bytes(b"")
    try:
        answers = client.run(_worker_check, str(probe))
    finally:
        probe.unlink(missing_ok=True)
    if not answers:
        raise CampaignError("the Dask cluster has no workers", key="--scheduler")
    for address, a in answers.items():
        if not a["tireroad"]:
            raise CampaignError(f"worker {address} ({a['host']}) cannot import tireroad; install "
                                "it in the workers' environment", key="--scheduler")
        if not a["sees_output"]:
            raise CampaignError(f"worker {address} ({a['host']}) does not see the output folder; "
                                "a campaign on a cluster needs a folder every worker shares",
                                file=out_dir)


# ============================================================================ the campaign

@dataclass
class CampaignResult:
    """What :func:`run_campaign` did.

    Attributes
    ----------
    out_dir : Path
    records : dict name -> marker (plan order); ``status`` done / failed / missing,
        ``source`` ran (this invocation) / reused (verified from an earlier one) / -
    ran, reused : list of run names
    wall_s : float, s — the whole invocation, cluster start-up included
    cluster_s : float, s — starting (or connecting to) the cluster
    stream_s : float, s — from the first submit to the last result
    stream_cpu_s : float, s — CPU time of this process (client, and on the embedded
        cluster its scheduler and nannies) over the same span: taken from the runs where
        the machine has no more cores than workers
    n_workers : int
    """

    out_dir: Path
    records: dict
    ran: list = field(default_factory=list)
    reused: list = field(default_factory=list)
    wall_s: float = 0.0
    cluster_s: float = 0.0
    stream_s: float = 0.0
    stream_cpu_s: float = 0.0
    n_workers: int = 0

    def count(self, status: str) -> int:
        return sum(1 for r in self.records.values() if r.get("status") == status)


def run_campaign(plan: Plan, out_dir, *, scheduler: str | None = None, workers: int | None = None,
                 client=None, progress: bool = True, console=None) -> CampaignResult:
    """Run every run of ``plan`` not already finished in ``out_dir``; write the index.

    Parameters
    ----------
    plan : Plan
    out_dir : path
        The campaign folder: ``runs/<name>/``, ``index.csv``, ``summary.json``,
        ``plots/``, ``report.md``, ``plan.toml`` (a copy).
    scheduler : str, optional
        ``tcp://host:port`` of an existing Dask scheduler.
    workers : int, optional
        Worker processes of the embedded LocalCluster (default: the CPU count).
    client : distributed.Client, optional
        Use this client (and its cluster) instead; it is left open.
    progress : bool
        Show a progress bar (done/total) on ``console`` (default: a rich Console on stderr).

    Returns
    -------
    CampaignResult
    """
    if scheduler and workers:
        raise CampaignError("--workers sizes the embedded cluster; with --scheduler the "
                            "cluster's own workers run the campaign", key="--workers")
    if workers is not None and int(workers) < 1:
        raise CampaignError(f"expected at least 1 worker, got {workers}", key="--workers")
    t_start = time.perf_counter()
    out = _prepare_out(out_dir)
    runs_dir = out / RUNS_DIR
    runs_dir.mkdir(exist_ok=True)
    if plan.text:
        (out / "plan.toml").write_text(plan.text, encoding="utf-8")
    result = CampaignResult(out, {})
    todo = []
    for run in plan.runs:
        marker = verify_run(runs_dir / run.name, run.fingerprint)
        if marker is not None:
            result.records[run.name] = {**marker, "source": "reused"}
            result.reused.append(run.name)
        else:
            result.records[run.name] = {"name": run.name, "status": "missing", "source": "-"}
            todo.append(run)
    _clean_staging(runs_dir)
    try:
        if todo:
            t0 = time.perf_counter()
            with CampaignCluster(scheduler, workers, client) as c:
                check_workers(c, out)
                result.n_workers = len(c.nthreads())
                result.cluster_s = time.perf_counter() - t0
                t0, c0 = time.perf_counter(), time.process_time()
                try:
                    _stream(c, plan, todo, runs_dir, result, progress, console, t_start)
                finally:
                    result.stream_s = time.perf_counter() - t0
                    result.stream_cpu_s = time.process_time() - c0
    finally:
        result.wall_s = time.perf_counter() - t_start
        write_index(out, plan, result)
    plots = plot_matrix(out, plan, result)
    write_campaign_report(out, plan, result, plots)
    return result


def _prepare_out(out_dir) -> Path:
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{uuid.uuid4().hex[:8]}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CampaignError(f"cannot write the campaign folder: {exc.strerror or exc}",
                            file=out) from None
    return out.resolve()


def _clean_staging(runs_dir: Path) -> None:
    """Remove staging folders left by runs that were cut off (a killed worker or command)."""
    for p in runs_dir.glob(".*.partial"):
        shutil.rmtree(p, ignore_errors=True)


def _stream(client, plan: Plan, todo: Sequence[Run], runs_dir: Path, result: CampaignResult,
            progress: bool, console, t_start: float) -> None:
    """Submit the runs, at most one per worker thread at a time, and collect them as
    they finish, keeping the index current.

    Holding back the rest on the client (rather than submitting all at once) keeps one
    run per worker on any scheduler, so a worker that dies holds only the run it was
    doing; the next run is submitted as soon as one finishes (a round trip of a few ms).
    """
    from distributed import as_completed

    pending = list(todo)
    futures, stream = {}, as_completed()

    def submit_next():
        run = pending.pop(0)
        fut = client.submit(execute_run, plan.job, run.params, run.name, run.fingerprint,
                            str(runs_dir), key=f"tireroad-run-{run.name}-{uuid.uuid4().hex[:8]}",
                            pure=False)
        futures[fut] = run
        stream.add(fut)

    def top_up(in_flight: int) -> int:
        slots = max(1, sum(client.nthreads().values()))
        while pending and in_flight < slots:
            submit_next()
            in_flight += 1
        return in_flight

    bar = _Progress(len(plan.runs), len(result.reused), progress, console)
    last_write, interval = time.perf_counter(), INDEX_WRITE_INTERVAL
    in_flight = top_up(0)
    try:
        with bar:
            for fut in stream:
                in_flight -= 1
                run = futures.pop(fut)
                in_flight = top_up(in_flight)     # the next run first: its worker is idle
                record = _collect(fut, run, plan)
                record["source"] = "ran"
                result.records[run.name] = record
                result.ran.append(run.name)
                bar.advance(run.name, record["status"] != "done")
                if time.perf_counter() - last_write > interval:
                    interval = _write_index_timed(plan, result, t_start) / INDEX_WRITE_SHARE
                    interval = max(INDEX_WRITE_INTERVAL, interval)
                    last_write = time.perf_counter()
    finally:
        for fut in futures:
            fut.cancel()


def _write_index_timed(plan: Plan, result: CampaignResult, t_start: float) -> float:
    """Rewrite the index while runs stream in; returns the CPU time it took (s).

    Its cost grows with the runs listed (about 0.2 ms each: 0.4 s at 2000 runs), so the
    caller spaces the rewrites by that time over `INDEX_WRITE_SHARE`: the parent's CPU
    is the workers' on a machine with as many cores as workers.
    """
    c0 = time.thread_time()
    result.wall_s = time.perf_counter() - t_start
    write_index(result.out_dir, plan, result)
    return time.thread_time() - c0


def _collect(fut, run: Run, plan: Plan) -> dict:
    """The marker a finished future returned; a dead worker or lost task as a failed run."""
    from distributed import KilledWorker

    try:
        return fut.result()
    except KilledWorker as exc:
        error = (f"KilledWorker: the worker process died while running it ({exc}); "
                 "run the campaign again to retry it")
    except Exception as exc:           # unpicklable job, cancelled future, cluster gone
        error = f"{type(exc).__name__}: {exc}"
    return {"name": run.name, "status": "failed", "fingerprint": run.fingerprint, "job": plan.job,
            "params": _jsonable(run.params), "headline": None, "error": error,
            "traceback": None, "wall_s": None, "worker": None}


class _Progress:
    """A rich progress bar of runs done/total (finished earlier ones count as done)."""

    def __init__(self, total: int, done: int, enabled: bool, console):
        self.enabled, self.failed = enabled, 0
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn, TimeRemainingColumn)

        self.progress = Progress(TextColumn("[bold]campaign"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("failed {task.fields[failed]}"), TimeElapsedColumn(),
                                 TimeRemainingColumn(), TextColumn("{task.description}"),
                                 console=console or Console(stderr=True))
        self.task = self.progress.add_task("", total=total, completed=done, failed=0)

    def __enter__(self):
        if self.enabled:
            self.progress.start()
        return self

    def __exit__(self, *exc):
        if self.enabled:
            self.progress.stop()
        return False

    def advance(self, name: str, failed: bool) -> None:
        self.failed += int(failed)
        if self.enabled:
            self.progress.update(self.task, advance=1, description=name, failed=self.failed)


# ============================================================================ index and summary

def headline_columns(headline) -> dict[str, float]:
    """The numeric leaves of a job's headline numbers as flat ``a.b.c`` columns.

    Dicts nest with '.'; a list of records (dicts) is keyed by the values of the string
    fields that differ between its records (a list of one record adds no key: the
    comparison table of a one-method run gives ``fixed_height.peak_Fz_N``); a list of
    numbers by position. The ``parameters`` entry is left out (the axes say it).
    """
    out: dict[str, float] = {}

    def walk(prefix: str, value):
        if isinstance(value, bool) or value is None or isinstance(value, str):
            return
        if isinstance(value, (int, float)):
            out[prefix] = float(value)
        elif isinstance(value, Mapping):
            for k, v in value.items():
                if not prefix and k == "parameters":
                    continue
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(value, list):
            if value and all(isinstance(v, Mapping) for v in value):
                keys = _record_keys(value)
                for rec in value:
                    key = ".".join(str(rec[k]) for k in keys)
                    walk(".".join(p for p in (prefix, key) if p), rec)
            else:
                for i, v in enumerate(value):
                    walk(f"{prefix}.{i}" if prefix else str(i), v)

    walk("", headline or {})
    return out


def _record_keys(records: Sequence[Mapping]) -> list[str]:
    """String fields present in every record whose values differ between records."""
    if len(records) < 2:
        return []
    common = [k for k, v in records[0].items() if isinstance(v, str)
              and all(isinstance(r.get(k), str) for r in records)]
    return [k for k in common if len({r[k] for r in records}) > 1]


INDEX_FIRST = ("name", "status", "source", "wall_s", "worker")


def index_rows(plan: Plan, result: CampaignResult) -> tuple[list[str], list[dict]]:
    """Column names and one row per run of the plan (plan order)."""
    rows, metric_names = [], {}
    for run in plan.runs:
        rec = result.records.get(run.name, {"status": "missing", "source": "-"})
        metrics = headline_columns(rec.get("headline")) if rec.get("status") == "done" else {}
        for k in metrics:
            metric_names.setdefault(k, None)
        row = {"name": run.name, "status": rec.get("status"), "source": rec.get("source", "-"),
               "wall_s": rec.get("wall_s"), "worker": rec.get("worker"),
               **{a: value_label(v) if isinstance(v, (list, Mapping)) else v
                  for a, v in run.axes.items()},
               **metrics, "error": rec.get("error")}
        rows.append(row)
    columns = [*INDEX_FIRST, *plan.axes, *metric_names, "error"]
    return columns, rows


def write_index(out: Path, plan: Plan, result: CampaignResult) -> None:
    """``index.csv`` (a row per run) and ``summary.json`` (counts, and every run's marker)."""
    columns, rows = index_rows(plan, result)
    tmp = out / "index.csv.tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in rows:
            w.writerow([_csv_cell(row.get(c)) for c in columns])
    os.replace(tmp, out / "index.csv")
    counts = {s: result.count(s) for s in ("done", "failed", "missing")}
    summary = {
        "title": plan.title, "job": plan.job, "plan": str(plan.source) if plan.source else None,
        "axes": _jsonable(plan.axes), "fixed": _jsonable(plan.fixed), "total": len(plan.runs),
        "counts": counts, "ran": len(result.ran), "reused": len(result.reused),
        "wall_s": result.wall_s, "cluster_start_s": result.cluster_s, "stream_s": result.stream_s,
        "workers": result.n_workers,
        "runs": [{k: v for k, v in result.records.get(r.name, {"name": r.name, "status": "missing"}).items()
                  if k != "params"} | {"axes": _jsonable(r.axes)} for r in plan.runs],
    }
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(_jsonable(summary), indent=2), encoding="utf-8")
    os.replace(tmp, out / "summary.json")


def _csv_cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.9g}"
    return str(value).replace("\n", " ")


def read_index(path) -> list[dict]:
    """Rows of an ``index.csv`` as dicts of strings."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


# ============================================================================ plots across the matrix

def plot_axes(plan: Plan) -> tuple[str | None, str | None, list[str]]:
    """(x axis, line-group axis, panel axes) of the comparison plots.

    x: the plan's choice, else the first axis of numbers with more than one value, else
    the first axis with more than one value. group: the plan's choice, else the contact
    axis, else the next varying axis. Panels: every other varying axis.
    """
    varying = [a for a, v in plan.axes.items() if len(v) > 1]
    x = plan.plots.x
    if x is None:
        numeric = [a for a in varying if all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                             for v in plan.axes[a])]
        x = (numeric or varying or [None])[0]
    group = plan.plots.group
    if group is None:
        rest = [a for a in varying if a != x]
        contact = [a for a in rest if a in CONTACT_PARAMS]
        group = (contact or rest or [None])[0]
    panels = [a for a in varying if a not in (x, group)]
    return x, group, panels


def plot_metrics(plan: Plan, columns: Sequence[str]) -> list[str]:
    """The index columns to plot: those the plan names (patterns allowed), else peaks."""
    if plan.plots.metrics:
        chosen = [c for c in columns if any(fnmatch.fnmatchcase(c, p) for p in plan.plots.metrics)]
        return chosen
    chosen = [c for c in columns if any(fnmatch.fnmatchcase(c, p) for p in DEFAULT_METRIC_PATTERNS)]
    return chosen[:MAX_DEFAULT_METRICS]


def plot_matrix(out: Path, plan: Plan, result: CampaignResult) -> list[tuple[Path, str]]:
    """One PNG per metric in ``plots/``: the metric against the x axis, a line per group
    value (markers only, side by side, where the x axis is not numbers), a panel per
    combination of the other axes. Labels are `metric_label` / `axis_label` (words and
    units, not index keys). Returns (path, caption) pairs."""
    x, group, panels = plot_axes(plan)
    columns, rows = index_rows(plan, result)
    metrics = plot_metrics(plan, [c for c in columns if c not in (*INDEX_FIRST, *plan.axes, "error")])
    if x is None or not metrics:
        return []
    folder = out / PLOTS_DIR
    folder.mkdir(exist_ok=True)
    panel_keys = list(itertools.product(*(plan.axes[a] for a in panels))) or [()]
    panel_keys = panel_keys[:MAX_PANELS]
    by_cell = {tuple(_axis_key(r.axes[a]) for a in plan.axes): row
               for r, row in zip(plan.runs, rows)}
    figures = []
    for metric in metrics:
        fig = metric_figure(plan, metric, x, group, panels, panel_keys, by_cell)
        path = folder / f"{LABEL_UNSAFE.sub('_', metric)}.png"
        save_plot(fig, path)
        caption = (f"{metric_label(metric)} against {axis_label(x)}"
                   + (f", a {'line' if _numeric(plan.axes[x]) else 'marker'} per "
                      f"{axis_label(group, units=False)}" if group else "")
                   + (f", a panel per {', '.join(axis_label(a, units=False) for a in panels)}"
                      if panels else "")
                   + f" (index.csv column `{metric}`); missing points are runs that failed or did "
                   "not run.")
        figures.append((path, caption))
    return figures


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def metric_figure(plan: Plan, metric: str, x: str, group: str | None, panels: Sequence[str],
                  panel_keys: Sequence[tuple], by_cell: Mapping):
    """The figure of one metric (see `plot_matrix`), Agg canvas, at least `PLOT_WIDTH_PX` wide."""
    import textwrap

    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    xs = list(plan.axes[x])
    numeric_x = _numeric(xs)
    groups = plan.axes[group] if group else [None]
    ncols = min(3, len(panel_keys))
    nrows = math.ceil(len(panel_keys) / ncols)
    fig = Figure(figsize=(max(PLOT_WIDTH_PX / PLOT_DPI, 4.6 * ncols + 2.0), 1.2 + 3.6 * nrows),
                 layout="constrained")
    FigureCanvasAgg(fig)
    axs = fig.subplots(nrows, ncols, squeeze=False)
    ylabel = metric_label(metric)
    for ax, pkey in zip(axs.flat, panel_keys):
        for k, gval in enumerate(groups):
            ys = []
            for xv in xs:
                cell = {x: xv, **dict(zip(panels, pkey))}
                if group:
                    cell[group] = gval
                key = tuple(_axis_key(cell.get(a, plan.axes[a][0])) for a in plan.axes)
                v = by_cell.get(key, {}).get(metric)
                ys.append(float(v) if isinstance(v, (int, float)) else float("nan"))
            label = value_label(gval) if group else None
            if numeric_x:
                ax.plot([float(v) for v in xs], ys, "o-", label=label)
            else:                    # categories: a marker per group, side by side, no lines
                dodge = (k - 0.5 * (len(groups) - 1)) * min(0.6 / len(groups), 0.15)
                ax.plot(np.arange(len(xs)) + dodge, ys, "o", ms=7, ls="none", label=label)
        if not numeric_x:
            ax.set_xticks(range(len(xs)), [value_label(v) for v in xs],
                          rotation=20 if len(xs) > 3 else 0)
            ax.set_xlim(-0.5, len(xs) - 0.5)
            ax.grid(alpha=0.3, axis="y")
        else:
            ax.grid(alpha=0.3)
        ax.set_xlabel(axis_label(x))
        ax.set_ylabel(ylabel)
        if panels:
            ax.set_title(", ".join(_axis_value(a, v) for a, v in zip(panels, pkey)), fontsize=10)
        ax.ticklabel_format(axis="y", useOffset=False)
    for ax in list(axs.flat)[len(panel_keys):]:
        ax.set_visible(False)
    if group:
        fig.legend(*axs.flat[0].get_legend_handles_labels(), title=axis_label(group),
                   loc="outside right upper", fontsize=9)
    title = f"{plan.title}: {ylabel}"
    fig.suptitle("\n".join(textwrap.wrap(title, int(11 * fig.get_figwidth()))), fontsize=12)
    return fig


def _axis_value(axis: str, value) -> str:
    """'road: pothole', 'speed: 10 km/h' (a panel's title)."""
    words, unit = AXIS_LABELS.get(axis) or _words(axis)
    return f"{words}: {value_label(value)}" + (f" {unit}" if unit else "")


def save_plot(fig, path: Path) -> Path:
    """Write ``fig`` (Agg canvas) as a PNG at least `PLOT_WIDTH_PX` wide."""
    try:
        fig.savefig(path, dpi=max(PLOT_DPI, PLOT_WIDTH_PX / fig.get_figwidth()))
    except OSError as exc:
        raise TireRoadError(f"cannot write: {exc.strerror or exc}", file=path) from None
    return path


# Words and units of the index's quantity keys (the jobs' headline names) and axis names.
QUANTITY_LABELS = {
    "peak_Fz_N": ("peak Fz", "N"), "peak_abs_Fx_N": ("peak |Fx|", "N"), "max_Fz_N": ("max Fz", "N"),
    "runin_Fz_N": ("run-in Fz", "N"), "rms_diff_Fz_N": ("RMS ΔFz vs enveloping", "N"),
    "rms_diff_Fx_N": ("RMS ΔFx vs enveloping", "N"),
    "wall_s_per_simulated_s": ("wall time per simulated second", "s/s"),
    "max_abs_lateral_error_m": ("max |lateral error|", "m"), "samples": ("samples", ""),
}
AXIS_LABELS = {"speed_kmh": ("speed", "km/h"), "speeds_kmh": ("speed", "km/h"),
               "methods": ("contact method", ""), "contact": ("contact method", ""),
               "road": ("road", ""), "roads": ("road", ""), "load_n": ("load", "N"),
               "lateral_offset": ("lateral offset", "m"), "start_s": ("start station", "m"),
               "dt": ("time step", "s"), "settle_s": ("settling time", "s"),
               "distance_m": ("distance", "m"), "tire": ("tire", ""), "vehicle": ("vehicle", "")}
UNIT_SUFFIXES = {"N": "N", "Nm": "N m", "m": "m", "s": "s", "kmh": "km/h", "deg": "deg",
                 "mm": "mm", "Hz": "Hz", "n": "N"}
CHANNEL = re.compile(r"^(FL|FR|RL|RR)_([FM])([xyz])$")
DEL_EXPONENT = re.compile(r"^\d+(\.\d+)?$")


def _words(token: str) -> tuple[str, str]:
    """(words, unit) of one key token: a known quantity, else '_unit' suffix split off."""
    if token in QUANTITY_LABELS:
        return QUANTITY_LABELS[token]
    head, _, tail = token.rpartition("_")
    if head and tail in UNIT_SUFFIXES:
        return head.replace("_", " "), UNIT_SUFFIXES[tail]
    return token.replace("_", " "), ""


def axis_label(axis: str | None, units: bool = True) -> str:
    """Words (and unit in brackets) of a plan axis: 'speed_kmh' -> 'speed [km/h]'."""
    if axis is None:
        return ""
    words, unit = AXIS_LABELS.get(axis) or _words(axis)
    return f"{words} [{unit}]" if units and unit else words


def metric_label(key: str) -> str:
    """Words and unit of an index column: 'runs.peak_abs_Fx_N.FL_Fx' -> 'FL peak |Fx| [N]',
    'table.fixed_height.peak_Fz_N' -> 'fixed height: peak Fz [N]',
    'runs.del.FL_Fz.5' -> 'FL Fz DEL, m = 5 [N]'.

    Tokens (split at '.'): 'runs' and 'table' are dropped; a wheel channel (FL_Fz) gives the
    corner (and its quantity when the key names no other); 'del' and 'peaks' their words;
    the quantity (`QUANTITY_LABELS`, else a '_N'/'_m'/... suffix) the words and the unit;
    what is left (modes, methods, run names) comes first, before a colon.
    """
    tokens = [t for t in key.split(".") if t not in ("runs", "table", "")]
    context, corner, channel, quantity, unit, extra = [], None, None, None, "", []
    for i, t in enumerate(tokens):
        m = CHANNEL.match(t)
        if m:
            corner, channel = m.group(1), m.group(2) + m.group(3)
            unit = unit or ("N" if m.group(2) == "F" else "N m")
        elif t == "del":
            quantity = "DEL"
        elif t == "peaks":
            quantity = quantity or ""
        elif quantity == "DEL" and DEL_EXPONENT.match(t):
            extra.append(f"m = {t}")
        elif t in ("max", "min") and channel is not None:
            extra.insert(0, t)
        elif t in QUANTITY_LABELS or _words(t)[1]:
            quantity, unit = _words(t)
        else:
            context.append(t.replace("_", " "))
    words = quantity or ""
    if channel and (not words or channel not in words):
        words = f"{channel} {words}".strip()
    if extra:
        words = f"{words} {extra[0]}" if extra[0] in ("max", "min") else words
        rest = [e for e in extra if e not in ("max", "min")]
        if rest:
            words += ", " + ", ".join(rest)
    label = " ".join(p for p in (corner, words) if p)
    if not label:                                 # no quantity known: the key's words
        label, context = " ".join(context) or key.replace("_", " ").replace(".", " "), []
    if context:
        label = f"{', '.join(context)}: {label}"
    return f"{label} [{unit}]" if unit else label


def _axis_key(value):
    return json.dumps(value, sort_keys=True, default=str)


def suspect_rows(result: CampaignResult) -> list[dict]:
    """The runs' suspect results by kind (`tireroad.vehicle.monitor.tally` rows with ``run``), from
    the ``suspects`` of each finished run's headline."""
    from tireroad.vehicle.monitor import tally

    return [{**row, "run": name} for name, rec in result.records.items()
            for row in tally(suspects=(rec.get("headline") or {}).get("suspects"))]


def write_campaign_report(out: Path, plan: Plan, result: CampaignResult,
                          figures: Sequence[tuple[Path, str]]) -> Path:
    """``report.md``: what was run, the counts, the failures, the plots."""
    from tireroad.vehicle.monitor import events_table
    from tireroad.analysis.report import write_report
    from tireroad.formats.markdown import markdown_table

    counts = {s: result.count(s) for s in ("done", "failed", "missing")}
    what = (f"`tireroad campaign`: the {plan.job} job over {len(plan.runs)} runs, the matrix of "
            + " x ".join(f"{a} ({len(v)})" for a, v in plan.axes.items())
            + f"; {counts['done']} done, {counts['failed']} failed, {counts['missing']} missing "
            f"({len(result.ran)} run now, {len(result.reused)} reused from an earlier invocation).")
    params = {**{f"axis {a}": ", ".join(value_label(v) for v in vals) for a, vals in plan.axes.items()},
              **{k: v for k, v in plan.fixed.items()}}
    sections = []
    failed = [r for r in result.records.values() if r.get("status") == "failed"]
    if failed:
        sections.append(("Failed runs", markdown_table(
            ["run", "error"], [[r["name"], r.get("error") or ""] for r in failed])))
    suspects = suspect_rows(result)
    if suspects:
        sections.append(("Suspect results", events_table(suspects, by_run=True)))
    sections.append(("Runs", "Every run's status, wall time and headline numbers: `index.csv`; "
                     "its outputs: `runs/<name>/`."))
    return write_report(out / "report.md", plan.title, what, params,
                        figures=list(figures), sections=sections)
