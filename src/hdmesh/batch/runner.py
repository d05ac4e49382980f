"""Running a batch on Dask: :func:`run_batch`.

Every job runs the real command (``main(argv)``, the CLI's entry point) in a Dask worker process;
the scheduler is ``distributed``'s, on a :class:`distributed.LocalCluster` of ``workers`` processes
with one thread each, bound to 127.0.0.1 (its dashboard on a free loopback port), or an existing
cluster (``scheduler=ADDRESS``).  A worker plugin imports the stages once per worker
(:class:`hdmesh.batch.plugin.Preload`).  Results land under ``root`` (one folder or stream per
job, written atomically by the commands themselves), with the log ``root/batch.jsonl``
(:mod:`hdmesh.batch.records`); ``root`` may be an fsspec URL, each result then uploaded from the
worker that made it (:mod:`hdmesh.batch.store`, :mod:`hdmesh.batch.upload`).
"""

from __future__ import annotations

import contextlib
import os
import time
import uuid
from dataclasses import dataclass, field

from hdmesh.batch import records as _records
from hdmesh.batch.manifest import Job, check_jobs, read_manifest
from hdmesh.batch.remote import is_url, needs_staging
from hdmesh.batch.store import open_store, root_of
from hdmesh.batch.upload import run_published
from hdmesh.batch.worker import run_job, run_staged
from hdmesh.errors import HdmeshError, ManifestError, MissingDependencyError, OptionError

__all__ = ["run_batch", "BatchResult", "Progress", "plan"]

_INSTALL = "hdmesh batch runs on Dask: pip install 'hdmesh[batch]' (dask[distributed])"


@dataclass(frozen=True)
class Progress:
    """What a ``progress`` callback of :func:`run_batch` receives: once when the workers are up
    (``record`` None), then after every job (its log record).

    Examples
    --------
    >>> ev = Progress(total=10, ok=3, failed=1, skipped=2, elapsed_s=4.0, eta_s=4.0, workers=2)
    >>> ev.done
    6
    """

    total: int
    ok: int
    failed: int
    skipped: int
    elapsed_s: float
    eta_s: float | None
    workers: int
    dashboard: str | None = None
    record: dict | None = None

    @property
    def done(self) -> int:
        return self.ok + self.failed + self.skipped


@dataclass(frozen=True)
class BatchResult:
    """The outcome of :func:`run_batch`: ``records`` (one log record per job, manifest order) and totals.

    Examples
    --------
    >>> res = BatchResult("/out", ({"name": "a", "status": "ok"}, {"name": "b", "status": "failed"}), 1.5, 2)
    >>> res.ok, res.failed, res.exit_code
    (['a'], ['b'], 1)
    """

    root: str
    records: tuple
    seconds: float
    workers: int
    scheduler: str | None = None
    dashboard: str | None = None
    startup_s: float = 0.0
    removed_stale: tuple = field(default=())
    #: ``{group: error line or None}``: the ``track --segment`` jobs combined (:mod:`hdmesh.batch.segments`)
    combined: dict = field(default_factory=dict)

    def names(self, status: str) -> list:
        return [r["name"] for r in self.records if r["status"] == status]

    @property
    def ok(self) -> list:
        return self.names("ok")

    @property
    def failed(self) -> list:
        return self.names("failed")

    @property
    def skipped(self) -> list:
        return self.names("skipped")

    @property
    def log(self) -> str:
        return f"{self.root}/{_records.LOG_NAME}" if is_url(self.root) else os.path.join(self.root, _records.LOG_NAME)

    @property
    def exit_code(self) -> int:
        """0 when no job failed (and every segmented job was combined), else 1 (the batch's exit status)."""
        return 1 if self.failed or any(self.combined.values()) else 0


def _spec(job: Job, root) -> dict:
    return {"name": job.name, "command": job.command, "inputs": job.inputs(root), "output": job.output(root),
            "argv": job.argv(root), "key": job.key, "source": job.source}


def plan(jobs, root, *, resume: bool = False):
    """``(to_run, skipped)``: the jobs to run and the records of those ``resume`` skips.

    A job is skipped when its output is complete and valid (:func:`hdmesh.batch.records.output_state`)
    and the log's last record of its name, if any, is of the same job (``key``) and finished; a job
    that reads a job being run is run too.

    Examples
    --------
    >>> import os, tempfile
    >>> from hdmesh.batch import Job
    >>> jobs = [Job("mesh3d", "/data/cat.off", "cat")]
    >>> to_run, skipped = plan(jobs, tempfile.mkdtemp(), resume=True)   # nothing done yet: all to run
    >>> [j.name for j in to_run], skipped
    (['cat'], {})
    """
    store = root if hasattr(root, "output_state") else open_store(root)
    root = store.root
    previous = store.read_log() if resume else {}
    skipped = {}
    for job in sorted(jobs, key=lambda j: bool(j.after)):  # a job after the jobs it reads
        prev = previous.get(job.name)
        why = store.output_state(job.command, job.output(root)) if resume else "no --resume"
        if why is None and prev is not None and (prev.get("key") != job.key or prev.get("status") == "failed"):
            why = "options changed" if prev.get("key") != job.key else "failed last time"
        if why is None and any(dep not in skipped for dep in job.after):
            why = "its input job runs"
        if why is None:
            rec = _spec(job, root)
            rec.update(status="skipped", error=None, seconds=0.0, peak_rss_mb=None,
                       figures=store.figures(job.command, job.output(root)),
                       note="outputs complete and valid (--resume)")
            skipped[job.name] = rec
    return [j for j in jobs if j.name not in skipped], skipped


def run_batch(manifest, root, *, main, check=None, workers: int | None = None, scheduler=None,
              memory_limit=None, resume: bool = False, encode: bool = False, options=None,
              progress=None) -> BatchResult:
    """Run every job of ``manifest`` on Dask; results under ``root``, the log in ``root/batch.jsonl``.

    Parameters
    ----------
    manifest : path, glob, sequence of them, or sequence of :class:`hdmesh.batch.Job`
        See :func:`hdmesh.batch.read_manifest` and ``docs/batch.md``.
    root : path or fsspec URL
        The folder for the results (created); one folder or ``.hdm`` stream per job, named by the job.
        A URL (``s3://bucket/run``, ``file:///shared/run``): each job writes into a worker-local folder
        and uploads its result there (:mod:`hdmesh.batch.upload`), the log is kept at ``ROOT/batch.jsonl``
        (:mod:`hdmesh.batch.store`).
    main : callable ``(argv) -> int``
        The command that runs a job: :func:`hdmesh.cli.main` (the batch stage ranks below the
        command line, so it is handed in; it reaches the workers by reference, as ``module.name``).
    check : callable ``(argv) -> None``, optional
        Checks a job's options up front (raises :class:`hdmesh.HdmeshError`); the CLI passes the
        parser's check, so a bad option stops the batch before anything runs.
    workers : int, optional
        Local cluster: its worker processes (default ``os.cpu_count()``).  With ``scheduler``: wait
        until that many workers are connected.
    scheduler : str or ``distributed.Client``, optional
        An existing cluster (``"tcp://host:8786"``) instead of a local one.
    memory_limit : str or number, optional
        Local cluster: each worker's memory limit (``"2GiB"``, ``"auto"``, 0 for none); the worker is
        restarted past it and the job it ran is failed.
    resume : bool
        Skip jobs whose outputs are complete and valid (:func:`plan`), redo the rest.
    encode, options :
        Passed to :func:`hdmesh.batch.read_manifest`.
    progress : callable(:class:`Progress`), optional
        Called when the workers are up and after every job (the library never prints).

    Returns
    -------
    :class:`BatchResult`; ``exit_code`` is 1 when a job failed.  Bad manifests and options raise
    :class:`hdmesh.ManifestError` / :class:`hdmesh.OptionError` before any job runs.

    Examples
    --------
    >>> from hdmesh.cli import main
    >>> res = run_batch("frames/", "out", main=main, workers=2, resume=True)  # doctest: +SKIP
    >>> res.exit_code, res.failed, res.records[0]["figures"]["nodes"]  # doctest: +SKIP
    (0, [], [250, 186, 139, 104, 78, 62])
    """
    t_start = time.perf_counter()
    if isinstance(manifest, (list, tuple)) and manifest and all(isinstance(j, Job) for j in manifest):
        jobs = check_jobs(manifest)
    else:
        jobs = read_manifest(manifest, options=options, encode=encode)
    if not callable(main):
        raise OptionError("main must be the command's entry point, e.g. hdmesh.cli.main")
    workers = _check_workers(workers, scheduler)
    memory_limit = _check_memory(memory_limit, scheduler)
    if check is not None:
        where = root_of(root)
        for job in jobs:
            try:
                check(job.argv(where))
            except HdmeshError as exc:
                raise ManifestError(f"{job.source}: {job.command}: {exc}") from None
    try:
        import distributed
    except ImportError:
        raise MissingDependencyError(_INSTALL) from None
    store = open_store(root)
    store.check()
    root = store.root
    with contextlib.ExitStack() as stack:
        store.lock(stack)
        removed = store.clean_stale([j.name for j in jobs])
        to_run, skipped = plan(jobs, store, resume=resume)
        previous = store.read_log()
        store.write_log(previous.values())  # drop a killed run's torn last line before appending
        done = dict(skipped)
        if to_run:
            client, n_workers, dashboard, address = _client(stack, distributed, scheduler, workers, memory_limit,
                                                            main)
        else:  # nothing to run (a resumed batch that had finished): no cluster
            client, n_workers, dashboard, address = None, 0, None, None
        startup = time.perf_counter() - t_start
        counts = {"ok": 0, "failed": 0, "skipped": 0}
        t0 = time.perf_counter()

        def emit(rec):
            if rec is not None:
                counts[rec["status"]] += 1
            if progress is None:
                return
            ran = counts["ok"] + counts["failed"]
            left = len(jobs) - sum(counts.values())
            elapsed = time.perf_counter() - t0
            eta = elapsed / ran * left if ran else None
            progress(Progress(len(jobs), counts["ok"], counts["failed"], counts["skipped"], elapsed,
                              eta if left else 0.0, n_workers, dashboard, rec))

        try:
            emit(None)
            for rec in skipped.values():
                store.append(rec)
                emit(rec)
            for rec in _run(client, distributed, to_run, root, main, skipped, store.remote):
                done[rec["name"]] = rec
                store.append(rec)
                emit(rec)
            combined = store.combine(jobs, done)
        finally:
            ordered = [done[j.name] if j.name in done else previous[j.name] for j in jobs
                       if j.name in done or j.name in previous]
            names = {j.name for j in jobs}
            store.write_log(ordered + [r for n, r in previous.items() if n not in names])
    recs = tuple(done[j.name] for j in jobs)
    return BatchResult(root, recs, time.perf_counter() - t_start, n_workers, address, dashboard, startup,
                       tuple(removed), combined)


def _run(client, distributed, jobs, root, main, skipped, remote=False):
    """Run ``jobs`` on the cluster, a job after the jobs it reads; yield each record as it finishes.

    At most as many jobs are submitted as the cluster has worker threads, the next as one finishes
    (Dask's ``as_completed(...).add``): a job is then on a worker only while it runs, so a worker
    that dies (over its memory limit, a crash) takes no queued job with it, and a job goes to the
    first worker free.  Dask places and runs each one.
    """
    if not jobs:
        return
    token = uuid.uuid4().hex[:8]
    finished = dict(skipped)
    waiting = list(jobs)  # manifest order
    running = {}
    done = distributed.as_completed(loop=client.loop)

    def ready():
        """The jobs whose inputs are finished, in order; those whose input job failed fail unrun."""
        out = []
        for job in list(waiting):
            if all(d in finished for d in job.after):
                waiting.remove(job)
                bad = [d for d in job.after if finished[d]["status"] == "failed"]
                if bad:
                    rec = _spec(job, root)
                    rec.update(status="failed", seconds=0.0, peak_rss_mb=None, figures={},
                               error=f"input job {bad[0]} failed: not run")
                    out.append(rec)
                else:
                    out.append(job)
        return out

    def submit(queue):
        slots = max(1, sum(client.nthreads().values())) - len(running)
        while queue and slots > 0:
            job = queue.pop(0)
            spec = _spec(job, root)
            # a URL ROOT: written in the worker, then uploaded; URL inputs: copied to the worker first
            run = run_published if remote else run_staged if needs_staging(spec) else run_job
            fut = client.submit(run, spec, main, key=f"hdmesh-{job.name}-{token}", pure=False, retries=0)
            running[fut.key] = (job, fut)
            done.add(fut)
            slots -= 1

    queue = []
    try:
        while waiting or queue or running:
            for item in ready():
                if isinstance(item, dict):
                    finished[item["name"]] = item
                    yield item
                else:
                    queue.append(item)
            submit(queue)
            if not running:
                if waiting and not queue:
                    raise HdmeshError(f"internal: jobs wait for inputs no job makes: {waiting[0].name} (please report)")
                continue
            fut = next(done)
            job, _ = running.pop(fut.key)
            try:
                rec = fut.result()
            except Exception as exc:  # noqa: BLE001 - the worker died (memory limit, crash) or was lost
                rec = _spec(job, root)
                rec.update(status="failed", seconds=None, peak_rss_mb=None, figures={}, error=_lost(exc))
            fut.release()
            finished[job.name] = rec
            yield rec
    finally:
        pending = [f for _, f in running.values() if not f.done()]
        if pending:
            client.cancel(pending)


def _lost(exc) -> str:
    name = type(exc).__name__
    if name == "KilledWorker":
        return "the worker running it died (over --memory-limit, or a crash): KilledWorker"
    return f"{name}: {str(exc).splitlines()[0] if str(exc) else ''}".rstrip(": ")


def _client(stack, distributed, scheduler, workers, memory_limit, main):
    """``(client, workers, dashboard link or None, scheduler address)``; closed by ``stack``."""
    import dask

    from hdmesh.batch.plugin import Preload

    if scheduler is None:
        kw = {} if memory_limit is None else {"memory_limit": memory_limit}
        import logging

        # a job holds no Dask data: nothing to spill, and a paused worker (memory above 80 %, which a
        # finished job's freed heap can keep it) would never run the next job; past 95 % the nanny
        # restarts it and its job fails (retried once)
        with dask.config.set({"distributed.scheduler.allowed-failures": 1, "distributed.worker.memory.target": False,
                              "distributed.worker.memory.spill": False, "distributed.worker.memory.pause": False}):
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL, **kw))
        client = stack.enter_context(distributed.Client(cluster))
        dashboard = cluster.dashboard_link if _have("bokeh") else None
    elif isinstance(scheduler, distributed.Client):
        client = scheduler
        dashboard = _link(client)
    else:
        try:
            client = stack.enter_context(distributed.Client(str(scheduler), timeout="15s"))
        except (OSError, TimeoutError) as exc:
            raise HdmeshError(f"--scheduler {scheduler}: cannot connect ({exc})") from None  # exit 1: not usage
        dashboard = _link(client)
    if workers is not None and scheduler is not None:
        try:
            client.wait_for_workers(workers, timeout=120)
        except TimeoutError:
            raise HdmeshError(f"--workers {workers}: fewer workers joined the cluster in 120 s") from None
    client.register_plugin(Preload(getattr(main, "__module__", None)))
    n = len(client.scheduler_info(n_workers=-1)["workers"]) if _takes_n_workers(client) else \
        len(client.scheduler_info()["workers"])
    return client, n, dashboard, client.scheduler.address


def _takes_n_workers(client) -> bool:
    import inspect

    return "n_workers" in inspect.signature(client.scheduler_info).parameters


def _link(client):
    try:
        return client.dashboard_link
    except Exception:  # noqa: BLE001 - a scheduler without an HTTP server
        return None


def _have(module: str) -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def _check_workers(workers, scheduler):
    if workers is None:
        return None if scheduler is not None else max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise OptionError(f"--workers must be a whole number >= 1, got {workers!r}")
    return workers


def _check_memory(limit, scheduler):
    if limit is None:
        return None
    if scheduler is not None:
        raise OptionError("--memory-limit applies to the local cluster; give it to the workers of the cluster "
                          "at --scheduler when they start (dask worker --memory-limit)")
    if isinstance(limit, str) and limit.strip().lower() != "auto":
        from dask.utils import parse_bytes

        try:
            parse_bytes(limit.strip())
        except (ValueError, TypeError):
            raise OptionError(f"--memory-limit must be a size like 2GiB or 500MB, 'auto' or 0, got {limit!r}") from None
    elif not isinstance(limit, str) and (isinstance(limit, bool) or not isinstance(limit, (int, float)) or limit < 0):
        raise OptionError(f"--memory-limit must be a size like 2GiB, 'auto' or 0, got {limit!r}")
    return limit
