"""A campaign on Dask: pluviations as tasks of their own (one per distinct stratum, shared
through the stratum cache), then every run that has no file yet, each a task retried alone
if it or its worker fails.

By default the cluster is a ``distributed.LocalCluster`` of worker processes, one task at a
time each, with ``cores // workers`` Numba threads and passive OpenMP waits
(:func:`rockimpact.parallel.worker_environment`): no thread spins on a core another worker
needs. ``scheduler`` runs on an existing cluster instead (its workers must see the campaign
folder and the stratum cache at the same paths, and should be started with the same
environment; docs/campaigns.rst shows dask-jobqueue on SLURM).
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ParameterError
from . import tasks
from .spec import Campaign, Run


@dataclass
class Outcome:
    """What one execution did.

    Attributes
    ----------
    done, ran : list of str
        Runs found finished on disk (skipped), and runs finished now.
    restarted : dict
        {key: step} of the runs that went on from a checkpoint.
    failed : dict
        {key: error} of runs that failed (after their retries).
    pluviated : list of str
        Strata pluviated now (cache keys).
    interrupted : bool
        Ctrl-C stopped it (every finished run is kept).
    workers, threads_per_worker : int
        The cluster (threads: Numba threads per worker; 0 if the cluster is not ours).
    scheduler : str
        The scheduler's address ("" where no cluster was needed).
    seconds : float
        [s].
    """

    done: list = field(default_factory=list)
    ran: list = field(default_factory=list)
    restarted: dict = field(default_factory=dict)
    failed: dict = field(default_factory=dict)
    pluviated: list = field(default_factory=list)
    interrupted: bool = False
    workers: int = 0
    threads_per_worker: int = 0
    scheduler: str = ""
    seconds: float = 0.0


@dataclass
class Plan:
    """The runs to do and the strata to pluviate first, before any work."""

    done: list
    todo: list
    strata: dict  # cache key -> the scene of its first run
    checkpoint_every: float | None = None

    def describe(self, campaign: Campaign) -> str:
        runs = campaign.runs()
        points = len(campaign.points)
        packings = "seed swept" if campaign.seeds is None else f"{len(campaign.seeds)} packing(s)"
        text = (f"campaign: {len(runs)} runs ({points} point(s), {packings}, models "
                f"{', '.join(campaign.models)}); {len(self.done)} done, {len(self.todo)} to run")
        if self.strata:
            grains, seconds = zip(*(s.pluviation().estimate(s.seed) for s in self.strata.values()))
            took = f"{max(seconds) / 60:.0f} min" if max(seconds) >= 90 else f"{max(seconds):.0f} s"
            text += (f"; {len(self.strata)} {'stratum' if len(self.strata) == 1 else 'strata'} "
                     f"to pluviate first (the largest about {max(grains):,} grains, roughly "
                     f"{took} on two cores)")
        return text


def plan(campaign: Campaign, folder) -> Plan:
    """Which runs of ``campaign`` have a file in ``folder`` and which not; the strata the
    latter need that the cache lacks."""
    from ..io.packings import cache_key, is_cached

    done, todo, strata = [], [], {}
    for run in campaign.runs():
        (done if tasks.run_path(folder, run.key).exists() else todo).append(run)
    for run in todo:
        if run.model != "dem-fe":
            continue
        plu = run.scene.pluviation()
        key = cache_key(plu.parameters(), run.scene.seed)
        if key not in strata and not is_cached(plu, run.scene.seed):
            strata[key] = run.scene
    return Plan(done, todo, strata, campaign.checkpoint_every)


def execute(campaign: Campaign, folder, workers: int | None = None,
            scheduler: str | None = None, progress: bool = True, say=None) -> Outcome:
    """Run every run of ``campaign`` that ``folder`` lacks; ``workers`` processes of a local
    cluster (default: one per core, at most one per run) or the cluster at ``scheduler``.
    ``say`` prints what happens (stderr by default)."""
    from ..io.packings import cache_folder

    say = say or _stderr
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                or workers < 1):
        raise ParameterError(f"workers must be a whole number >= 1, got {workers!r} [-]")
    folder = Path(folder)
    (folder / "runs").mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    todo = plan(campaign, folder)
    say(todo.describe(campaign))
    outcome = Outcome(done=[r.key for r in todo.done])
    if not todo.todo:
        return outcome
    cache = str(cache_folder())
    with _client(scheduler, workers, len(todo.todo), cache, outcome) as client:
        say(f"campaign: {outcome.workers} worker(s)"
            + (f" x {outcome.threads_per_worker} Numba thread(s)" if outcome.threads_per_worker
               else "") + f", scheduler {outcome.scheduler}")
        _submit_and_wait(client, todo, folder, cache, outcome, progress, say)
    outcome.seconds = time.perf_counter() - start
    return outcome


def _submit_and_wait(client, todo: Plan, folder: Path, cache: str, outcome: Outcome,
                     progress: bool, say) -> None:
    from distributed import as_completed
    from tqdm import tqdm

    from ..io.packings import cache_key

    strata = {key: client.submit(tasks.pluviate, scene, cache, key=f"pluviate-{key}",
                                 retries=1, priority=10, pure=False)
              for key, scene in todo.strata.items()}
    futures = {}
    for run in todo.todo:
        stratum = None
        if run.model == "dem-fe":
            stratum = strata.get(cache_key(run.scene.pluviation().parameters(), run.scene.seed))
        futures[client.submit(tasks.run, run, str(folder), cache, stratum,
                              todo.checkpoint_every, key=run.key, retries=1, pure=False)] = run
    bar = tqdm(total=len(futures), unit="run", desc="campaign", disable=not progress)
    try:
        for future in as_completed(futures):
            run = futures[future]
            try:
                done = future.result()
                outcome.ran.append(run.key)
                if done["restarted_at_step"] >= 0:
                    outcome.restarted[run.key] = done["restarted_at_step"]
            except Exception as error:  # noqa: BLE001 - reported, the others go on
                outcome.failed[run.key] = f"{type(error).__name__}: {error}"
                bar.write(f"campaign: run {run.key} ({_point(run)}) failed: "
                          f"{outcome.failed[run.key]}")
            bar.update()
    except KeyboardInterrupt:
        outcome.interrupted = True
        client.cancel(list(futures) + list(strata.values()))
    finally:
        bar.close()
    if outcome.interrupted:
        say(f"campaign: interrupted; every finished run is kept ({len(outcome.ran)} of them "
            "finished now), rerun the same command to do the rest")
    outcome.pluviated = [k for k, f in strata.items() if f.status == "finished"]


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None, runs: int, cache: str,
            outcome: Outcome):
    """A Dask client of the cluster at ``scheduler``, or of a local cluster sized to this
    machine; closed on the way out."""
    from distributed import Client, LocalCluster

    from ..parallel import available_cores, worker_environment

    if scheduler:
        with Client(scheduler) as client:
            outcome.scheduler = scheduler
            outcome.workers = len(client.scheduler_info().get("workers", {}))
            yield client
        return
    cores = available_cores()
    n = int(workers) if workers else max(1, min(cores, runs))
    env = {**worker_environment(n, cores), "ROCKIMPACT_CACHE": cache}
    outcome.workers, outcome.threads_per_worker = n, int(env["NUMBA_NUM_THREADS"])
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, env=env,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        outcome.scheduler = cluster.scheduler_address
        client.register_plugin(_leave_interrupts_to_the_client())
        yield client


def _leave_interrupts_to_the_client():
    """A worker plugin: the local workers ignore Ctrl-C, which reaches every process of the
    terminal's group; the client cancels their tasks and closes the cluster itself."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class IgnoreInterrupts(WorkerPlugin):
        name = "rockimpact-ignore-sigint"

        def setup(self, worker) -> None:
            import signal
            import threading

            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    return IgnoreInterrupts()
