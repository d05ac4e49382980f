"""What runs in a Dask worker: one job through the real command line, and the once-per-worker start-up.

:func:`run_job` calls the command's ``main(argv)`` (``hdmesh.cli.main``, handed in by the caller:
the batch stage ranks below the command line) in the worker process, with stdout and stderr
captured, so a job's result is byte-identical to ``hdmesh ARGV`` run alone.  It never raises: a
failure (the command's one error line, an exit code, an unexpected exception) is the record's
``status`` and ``error``.  Its peak memory is the worker's resident high-water mark during the job
(Linux: reset before it through ``/proc/self/clear_refs``; elsewhere the process's peak so far,
``peak_scope: "process"``).

:func:`preload` (run by the worker plugin :class:`hdmesh.batch.plugin.Preload` when a worker
starts) pays the start-up once per worker process: it imports every stage a job uses (NumPy, SciPy,
numba and the kernels' modules, the command line), so that no job does; numba's cached kernels,
once loaded by a worker's first job, stay loaded for its next ones.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import resource
import sys
import time

__all__ = ["run_job", "run_staged", "preload", "peak_rss_reset", "peak_rss_mb", "STAGES"]

#: the modules a worker imports once, before its first job
STAGES = ("hdmesh.image2d.hierarchy", "hdmesh.tetra3d", "hdmesh.codec", "hdmesh.video", "hdmesh.io.outputs",
          "hdmesh.batch.records")

_STATE = {"jobs": 0, "preloaded": None}


def peak_rss_reset() -> bool:
    """Reset this process's resident high-water mark (Linux); False where that is not possible."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def peak_rss_mb() -> float:
    """The resident high-water mark (MiB): ``VmHWM`` on Linux, else ``ru_maxrss``."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (2**20 if sys.platform == "darwin" else 1024)


def preload(modules=STAGES) -> float:
    """Import ``modules`` (once per process); returns the seconds it took the first time."""
    if _STATE["preloaded"] is None:
        t0 = time.perf_counter()
        for m in modules:
            importlib.import_module(m)
        _STATE["preloaded"] = time.perf_counter() - t0
    return _STATE["preloaded"]


def _error_line(err: str) -> str | None:
    lines = [ln.strip() for ln in err.splitlines() if ln.strip()]
    for ln in reversed(lines):
        if ": error: " in ln:
            return ln.split(": error: ", 1)[1]
    return lines[-1] if lines else None


def run_job(spec: dict, main) -> dict:
    """Run one job in this process: ``main(spec["argv"])``; returns its log record (never raises).

    ``spec`` is the record so far (name, command, argv, output, ...).
    """
    from hdmesh.batch.records import figures
    from hdmesh._version import __version__

    rec = dict(spec)
    rec.update(status="failed", error=None, seconds=0.0, peak_rss_mb=None, figures={}, pid=os.getpid(),
               hdmesh_version=__version__, worker_jobs_before=_STATE["jobs"],
               preload_s=None if _STATE["preloaded"] is None else round(_STATE["preloaded"], 3))
    try:
        from distributed import get_worker

        rec["worker"] = get_worker().address
    except (ImportError, ValueError):
        rec["worker"] = None
    _STATE["jobs"] += 1
    scope = "job" if peak_rss_reset() else "process"
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    code = None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = int(main(list(spec["argv"])) or 0)
    except SystemExit as exc:  # argparse refuses an option (a manifest checked beforehand never gets here)
        code = exc.code if isinstance(exc.code, int) else 2
    except Exception as exc:  # noqa: BLE001 - one job's bug must not stop the batch
        rec["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}".rstrip(": ")
        rec["internal_error"] = True
    rec["seconds"] = round(time.perf_counter() - t0, 4)
    rec["peak_rss_mb"] = round(peak_rss_mb(), 1)
    rec["peak_scope"] = scope
    rec["exit_code"] = code
    notes = [ln.strip() for ln in err.getvalue().splitlines() if ": note: " in ln]
    if notes:
        rec["notes"] = notes
    if code == 0:
        rec["status"] = "ok"
        rec["figures"] = figures(spec["command"], spec["output"])
    elif rec["error"] is None:
        rec["error"] = _error_line(err.getvalue()) or f"exit code {code}"
    return rec


def run_staged(spec: dict, main) -> dict:
    """:func:`run_job` on worker-local copies of the job's URL inputs."""
    import hashlib
    import re
    import shutil
    import tempfile

    from hdmesh.batch.remote import fetch, is_url

    safe = re.sub(r"[^A-Za-z0-9._+-]", "_", spec["name"])
    where = hashlib.sha256(spec["output"].encode("utf-8")).hexdigest()[:8]  # two ROOTs' same job never meet
    stage = os.path.join(tempfile.gettempdir(), "hdmesh-stage", f"{spec['key']}-{where}-{safe}")
    shutil.rmtree(stage, ignore_errors=True)  # a dead worker's copies of this job
    local = dict(spec)
    try:
        argv = list(spec["argv"])
        inputs = {}
        for label, p in spec["inputs"].items():
            if not is_url(p):
                inputs[label] = p
                continue
            dest = os.path.join(stage, label)
            os.makedirs(dest)
            try:
                inputs[label] = fetch(p, dest)
            except Exception as exc:  # noqa: BLE001 - the job fails, the batch goes on
                rec = dict(spec)
                rec.update(status="failed", error=f"{label} {p}: cannot copy it ({type(exc).__name__}: {exc})",
                           seconds=0.0, peak_rss_mb=None, figures={})
                return rec
            argv = [inputs[label] if a == p else a for a in argv]
        local.update(argv=argv)
        rec = run_job(local, main)
        rec["inputs"] = spec["inputs"]
        rec["staged_inputs"] = inputs
        return rec
    finally:
        shutil.rmtree(stage, ignore_errors=True)
