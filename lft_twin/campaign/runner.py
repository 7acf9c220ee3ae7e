"""Running a campaign: on a local process pool, on a Dask cluster, or inline; resumable.

Output folder::

    campaign.toml         the campaign file as given
    registry.sqlite       plan and finished runs (lft_twin.campaign.registry)
    runs/<run_id>/        one folder per finished run: outcome.json (status, diagnosis, figures),
                          summary.json and runs.csv of lft_twin.api.run_scenario (recording.rrd on request)
    results.parquet/.csv  the results table (lft_twin.campaign.results)
    rig_runs.parquet/.csv one row per rig run

Nothing is lost: a worker runs in ``runs/.tmp-<run_id>-<pid>-<tag>/`` and renames the folder to
``runs/<run_id>/`` when it is complete (a rename is atomic on one file system); the main process then
records the run in the registry in one transaction. A campaign killed at any moment and started again
with the same command deletes the temporary folders of dead processes, records the complete folders
whose registry row was lost with the kill, and runs only what is missing.
"""
from __future__ import annotations

import concurrent.futures as cf
from concurrent.futures.process import BrokenProcessPool
import json
import multiprocessing
import os
import shutil
import socket
import sys
import time
import traceback
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from lft_twin.campaign.registry import Registry
from lft_twin.campaign.spec import CampaignError, CampaignSpec
from lft_twin.errors import LftTwinError
from lft_twin.models.parts.layout import RigLayout
from lft_twin.outputs import atomic_write, jsonable
from lft_twin.parallel import pool as parallel_pool

__all__ = ["RunTask", "CampaignReport", "execute_run", "run_campaign", "InlineExecutor", "make_executor", "spec_meta",
           "load_info"]

OUTCOME_FILE = "outcome.json"
#: How long to wait for a Dask scheduler to answer, s (assumed: a cluster on the same network
#: answers in well under a second; a wrong address should fail quickly).
SCHEDULER_TIMEOUT_S = 10.0
TMP_PREFIX = ".tmp-"


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run (plain data: it travels to a process or a Dask worker).

    Attributes
    ----------
    run_id : str
    scenario_dict : dict
        The run's scenario as a TOML dict (:meth:`CampaignSpec.scenario_dict`).
    source : str
        Base scenario file (messages, relative ``pid_file``).
    runs_dir : str
        The campaign's ``runs/`` folder (on a file system every worker sees).
    record : str
        ``"none"``, ``"full"`` or ``"decimated"`` Rerun recording of the run.
    error_estimate : str
        ``"none"``, ``"cheap"`` or ``"half-step"``.
    """

    run_id: str
    scenario_dict: dict = field(hash=False)
    source: str = "<dict>"
    runs_dir: str = "."
    record: str = "none"
    error_estimate: str = "cheap"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


#: Signal rate of a decimated recording, Hz (assumed: a tenth of the 500 Hz DAQ loop still shows the
#: load steps and the slide; poses at a tenth of their rate, the patch's wear profiles all kept).
DECIMATED_SIGNAL_HZ = 50.0


def _write_decimated_recording(path: Path, report) -> None:
    """A Rerun recording with every k-th signal sample (k = DAQ rate / DECIMATED_SIGNAL_HZ), every
    10th pose and patch snapshot, and every run's wear profile."""
    import dataclasses

    import numpy as np

    from lft_twin.recording import write_recording

    res = report.result
    k = max(1, int(round(report.scenario.controller.daq_rate_hz / DECIMATED_SIGNAL_HZ)))
    s = res.series
    series = dataclasses.replace(s, t_s=np.asarray(s.t_s)[::k], signals={n: np.asarray(v)[::k] for n, v in s.signals.items()})
    poses = None
    if res.poses is not None:
        poses = dataclasses.replace(res.poses, t_s=np.asarray(res.poses.t_s)[::10],
                                    bodies={n: np.asarray(v)[::10] for n, v in res.poses.bodies.items()})
    patch = None
    if res.patch is not None:
        patch = dataclasses.replace(res.patch, t_s=np.asarray(res.patch.t_s)[::10],
                                    pressure_pa=np.asarray(res.patch.pressure_pa)[::10])
    write_recording(path, series=series, poses=poses, patch=patch, runs=res.runs, recording_name=report.scenario.name)


def execute_run(task: RunTask) -> dict:
    """Run one campaign run and leave its complete folder at ``runs/<run_id>/``.

    Returns the outcome dict (``run_id``, ``status``, ``diagnosis``, ``metrics``, ``wall_time_s``,
    ``worker``), which is also ``runs/<run_id>/outcome.json``. An invalid scenario (refused by the
    scenario's validation or the scene build) is status ``invalid``; a run stopped by the twin
    (divergence, worn-through sample) or by an unexpected error is ``failed``; neither raises.
    """
    from lft_twin.api import run_scenario
    from lft_twin.campaign.metrics import run_metrics
    from lft_twin.scenario import ScenarioError, scenario_from_dict
    from lft_twin.scene import SceneError
    from lft_twin.sim import BuildError

    runs_dir = Path(task.runs_dir)
    final = runs_dir / task.run_id
    if (final / OUTCOME_FILE).is_file():  # finished by another process (an orphan of a killed campaign)
        return json.loads((final / OUTCOME_FILE).read_text(encoding="utf-8"))
    tmp = runs_dir / f"{TMP_PREFIX}{task.run_id}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    t0 = time.perf_counter()
    outcome = {"run_id": task.run_id, "status": "ok", "diagnosis": "", "metrics": {},
               "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        try:
            sc = scenario_from_dict(task.scenario_dict, source=task.source)
            report = run_scenario(sc, tmp, record=task.record == "full", error_estimate=task.error_estimate)
            if task.record == "decimated":
                _write_decimated_recording(tmp / "recording.rrd", report)
            outcome["metrics"] = run_metrics(report)
        except (ScenarioError, BuildError, SceneError) as exc:
            outcome.update(status="invalid", diagnosis=f"{type(exc).__name__}: {exc}")
        except LftTwinError as exc:
            outcome.update(status="failed", diagnosis=f"{type(exc).__name__}: {exc}")
        except Exception as exc:  # noqa: BLE001 - recorded with its diagnosis; the campaign goes on
            last = traceback.extract_tb(exc.__traceback__)[-1]
            outcome.update(status="failed", diagnosis=f"unexpected {type(exc).__name__}: {exc} "
                                                      f"(at {Path(last.filename).name}:{last.lineno})")
        outcome["wall_time_s"] = time.perf_counter() - t0
        atomic_write(tmp / OUTCOME_FILE, json.dumps(jsonable(outcome), indent=1))
        try:
            os.rename(tmp, final)
        except OSError:
            if (final / OUTCOME_FILE).is_file():  # someone else finished it first: same seed, same result
                shutil.rmtree(tmp, ignore_errors=True)
                return json.loads((final / OUTCOME_FILE).read_text(encoding="utf-8"))
            if final.exists():  # an incomplete folder cannot be there (only complete ones are renamed)
                shutil.rmtree(final, ignore_errors=True)
            os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return outcome


class InlineExecutor(cf.Executor):
    """A ``concurrent.futures`` executor that runs each task in the calling process when it is
    submitted (``--workers 1``: no process start-up, easy to debug)."""

    def submit(self, fn, /, *args, **kwargs):
        f = cf.Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            if isinstance(exc, KeyboardInterrupt):
                raise
            f.set_exception(exc)
        return f


def make_executor(workers: int | None = None, scheduler: str | None = None):
    """The executor for a campaign and a closer for it.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (default: the CPU count); 1 runs inline in this process.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``): the runs go to its workers
        through :meth:`distributed.Client.get_executor` (the same ``concurrent.futures``
        interface). Every worker needs lft-twin installed and the output folder on a shared file
        system.

    Returns
    -------
    executor, close : concurrent.futures.Executor, callable
    """
    if scheduler:
        from distributed import Client

        try:
            client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
        except (OSError, TimeoutError) as exc:
            raise CampaignError(f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({exc}); allowed "
                                f"the address of a running scheduler, e.g. tcp://127.0.0.1:8786") from exc
        ex = client.get_executor(pure=False)

        def close():
            ex.shutdown(wait=False)
            client.close()

        return ex, close
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise CampaignError(f"--workers {n}: allowed a whole number >= 1")
    if n == 1:
        ex = InlineExecutor()
        return ex, lambda: None
    # forkserver: workers start from a clean interpreter, not a fork of a process with threads
    ex = parallel_pool(n, mp_context=multiprocessing.get_context("forkserver"))
    return ex, lambda: ex.shutdown(wait=False, cancel_futures=True)


@dataclass
class CampaignReport:
    """What :func:`run_campaign` did.

    Attributes
    ----------
    out_dir : Path
    counts : dict
        Planned runs and recorded runs per status.
    ran_now : int
        Runs finished in this call.
    wall_time_s : float
        Wall time of this call, s.
    tables : list of Path
        The results files written.
    """

    out_dir: Path
    counts: dict
    ran_now: int
    wall_time_s: float
    tables: list


def spec_meta(spec: CampaignSpec) -> dict:
    """What a finished folder keeps of its campaign for the analyses (``registry.sqlite`` meta)."""
    return {"source": spec.source, "factors": [f.__dict__ for f in spec.factors], "design": spec.design.__dict__,
            "outputs": list(spec.outputs), "replicates": spec.replicates, "seed": spec.seed}


def load_info(out_dir) -> dict:
    """The campaign information stored in a campaign folder's registry (see :func:`spec_meta`),
    plus ``name``.

    Raises
    ------
    CampaignError
        The folder has no registry.
    """
    path = Path(out_dir) / "registry.sqlite"
    if not path.is_file():
        raise CampaignError(f"{out_dir}: not a campaign folder (no registry.sqlite); allowed the --out folder of "
                            f"lft-twin campaign")
    reg = Registry(path)
    try:
        info = {k: reg.meta_json(k) for k in ("source", "factors", "design", "outputs", "replicates", "seed")}
        info["name"] = reg.meta().get("name", "")
    finally:
        reg.close()
    return info


LOCK_FILE = "campaign.lock"


def _lock_folder(out: Path):
    """Hold an exclusive lock on ``out/campaign.lock`` for the life of the returned file (the
    kernel drops it when the process ends, however it ends).

    Raises
    ------
    CampaignError
        Another process runs a campaign in this folder.
    """
    import fcntl

    fh = open(out / LOCK_FILE, "a+", encoding="utf-8")
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        fh.seek(0)
        other = fh.read().strip() or "?"
        fh.close()
        raise CampaignError(f"{out}: another campaign process ({other}) is running in this folder; allowed one "
                            f"process per --out folder (wait for it, or stop it and run the command again)") from exc
    fh.seek(0)
    fh.truncate()
    fh.write(f"pid {os.getpid()} on {socket.gethostname()}")
    fh.flush()
    return fh


def _clean_tmp(runs_dir: Path) -> int:
    """Delete the temporary run folders of processes that are gone; returns how many."""
    n = 0
    for p in runs_dir.glob(f"{TMP_PREFIX}*"):
        try:
            pid = int(p.name.rsplit("-", 2)[-2])
        except (ValueError, IndexError):
            pid = -1
        if pid <= 0 or not _pid_alive(pid):
            shutil.rmtree(p, ignore_errors=True)
            n += 1
    return n


def _ingest_orphans(runs_dir: Path, reg: Registry, planned: set[str]) -> int:
    """Record complete run folders that have no registry row (killed between rename and commit)."""
    done = reg.done_ids()
    n = 0
    for p in sorted(runs_dir.iterdir()):
        if p.name.startswith(TMP_PREFIX) or p.name in done or p.name not in planned:
            continue
        f = p / OUTCOME_FILE
        if f.is_file():
            reg.record(json.loads(f.read_text(encoding="utf-8")))
            n += 1
    return n


def run_campaign(spec: CampaignSpec, out_dir, *, workers: int | None = None, scheduler: str | None = None,
                 executor: cf.Executor | None = None, progress: bool = False, echo=None,
                 retry_failed: bool = False) -> CampaignReport:
    """Run (or resume) a campaign into ``out_dir``.

    Parameters
    ----------
    spec : CampaignSpec
    out_dir : path
        Output folder (created). A folder holding another campaign is refused.
    workers : int, optional
        Local processes (default CPU count; 1: inline).
    scheduler : str, optional
        Dask scheduler address (see :func:`make_executor`).
    executor : concurrent.futures.Executor, optional
        Use this executor instead (tests: a Dask LocalCluster's ``client.get_executor()``).
    progress : bool
        tqdm progress bar over runs, with ETA, on stderr.
    echo : callable, optional
        Called with one line per finished run.
    retry_failed : bool
        Run the failed and invalid runs again.

    Returns
    -------
    CampaignReport
    """
    from lft_twin.campaign.results import write_tables

    t0 = time.perf_counter()
    out = Path(out_dir)
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    lock = _lock_folder(out)
    reg = Registry(out / "registry.sqlite")
    try:
        plan = spec.plan()
        reg.init_plan(spec.name, spec.fingerprint(), plan, extra=spec_meta(spec))
        if spec.text and not (out / "campaign.toml").exists():
            atomic_write(out / "campaign.toml", spec.text)
        if retry_failed:
            failed = [r["run_id"] for r in reg.runs() if r["status"] != "ok"]
            for rid in failed:
                shutil.rmtree(runs_dir / rid, ignore_errors=True)
            reg.forget_failed()
        _clean_tmp(runs_dir)
        _ingest_orphans(runs_dir, reg, {r.run_id for r in plan})
        done = reg.done_ids()
        todo = sorted((r for r in plan if r.run_id not in done), key=lambda r: r.order_index)
        ran = 0
        if todo:
            ran = _execute(spec, reg, todo, runs_dir, len(plan), len(done), workers, scheduler, executor,
                           progress, echo)
        _clean_tmp(runs_dir)
        tables = write_tables(out, spec, reg)
        return CampaignReport(out, reg.counts(), ran, time.perf_counter() - t0, tables)
    finally:
        reg.close()
        lock.close()


def _line(o: dict, factors: dict) -> str:
    f = ", ".join(f"{k}={v}" for k, v in factors.items())
    if o["status"] != "ok":
        return f"{o['run_id']} ({f}): {o['status']}: {o['diagnosis']}"
    m = o["metrics"]
    return (f"{o['run_id']} ({f}): COF {m.get('mean_cof', float('nan')):.3f}, wear {m.get('true_wear_rate_mg_per_m', float('nan')):.3f} "
            f"mg/m (scale {m.get('scale_wear_rate_mg_per_m', float('nan')):.3f}), {o.get('wall_time_s', 0):.1f} s")


#: Simulated time of one run beyond its slide, s, for :func:`longest_first` (assumed: homing,
#: loading, the travel to the scale and back and the weighing take some 10 s at the default speeds).
RUN_OVERHEAD_S = 10.0


def longest_first(spec, todo: list) -> list:
    """The runs in the order a pool should start them: the longest expected first (runs times the
    slide's duration at the run's sliding speed, plus :data:`RUN_OVERHEAD_S` per run), so the last
    runs to start are short and the workers finish together. The results do not depend on the
    order (every run has its own seed); the plan's randomised ``order_index`` stays on record as
    the order the rig would run them in."""
    slide_m = RigLayout().sliding_distance_m

    def cost(r) -> float:
        sc = spec.scenario(r)
        n = sc.test.n_runin_runs + sc.test.n_measured_runs
        return n * (slide_m / sc.test.sliding_speed_m_per_s + RUN_OVERHEAD_S)

    return sorted(todo, key=lambda r: (-cost(r), r.order_index))


def _execute(spec, reg, todo, runs_dir, n_planned, n_done, workers, scheduler, executor, progress, echo) -> int:
    ex, close = (executor, lambda: None) if executor is not None else make_executor(workers, scheduler)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_planned, initial=n_done, unit="run", desc=spec.name, file=sys.stderr, smoothing=0.1)
    ran = 0
    futures = {}

    def handle(fut, r):
        nonlocal ran
        try:
            o = fut.result()
        except BrokenProcessPool as exc:
            raise CampaignError(f"{runs_dir.parent}: a worker process died ({exc}); the finished runs are kept: "
                                f"run the same command again to resume") from exc
        except Exception as exc:  # noqa: BLE001 - a run that could not even report is still recorded
            o = {"run_id": r.run_id, "status": "failed", "diagnosis": f"worker error {type(exc).__name__}: {exc}",
                 "metrics": {}, "wall_time_s": None, "worker": "?"}
        reg.record(o)
        ran += 1
        if bar is not None:
            bar.update(1)
            if echo is not None:
                bar.write(_line(o, r.factors))
        elif echo is not None:
            echo(_line(o, r.factors))

    if not isinstance(ex, InlineExecutor):
        todo = longest_first(spec, todo)
    try:
        for r in todo:
            task = RunTask(r.run_id, spec.scenario_dict(r), spec.base_source, str(runs_dir), spec.record,
                           spec.error_estimate)
            fut = ex.submit(execute_run, task)
            if isinstance(ex, InlineExecutor):  # already done: record it before the next one starts
                handle(fut, r)
            else:
                futures[fut] = r
        for fut in cf.as_completed(futures):
            handle(fut, futures[fut])
    finally:
        for f in futures:
            f.cancel()
        if bar is not None:
            bar.close()
        close()
    return ran
