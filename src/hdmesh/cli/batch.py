"""``hdmesh batch``: many mesh2d / mesh3d / encode / track jobs at once, on Dask (docs/batch.md).

Each job runs the real subcommand (:func:`hdmesh.cli.main`) in a Dask worker process, so its
result is byte-identical to running ``hdmesh ARGV`` alone; ``ROOT/batch.jsonl`` gets one record per
job.  Exit status: 0 when every job finished (or was skipped by ``--resume``), 1 when a job failed
(the summary line names them) or the manifest is bad (a malformed record, a missing input, a job's
bad options: nothing runs), 2 for a bad option of the batch itself (nothing runs).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import shlex
import sys

EPILOG = """\
examples:
  hdmesh batch frames/ -o out                 every image (mask NAME_mask.png beside it) -> mesh2d
  hdmesh batch 'models/*.off' -o out --encode mesh3d of each model, then its stream out/NAME.hdm
  hdmesh batch jobs.jsonl -o out --workers 4  one job a line: {"command": "mesh2d", "input": "f.png",
                                              "mask": "m.png", "args": ["--nodes", "300"]}
  hdmesh batch jobs.csv -o out --resume       skip the jobs whose results are complete, redo the rest
  hdmesh batch frames/ -o out --mesh2d-args='--nodes 400 --no-png'   options for every mesh2d job
  hdmesh batch jobs.jsonl -o out --scheduler tcp://10.0.0.5:8786     an existing Dask cluster
  hdmesh batch frames/ -o out --dry-run       list the jobs and their command lines, run nothing
  hdmesh batch s3://b/davis/ -o s3://b/run --scheduler tcp://10.0.0.5:8786   manifest and ROOT on fsspec URLs

MANIFEST: a folder, a glob (quoted), files, a CSV or a JSON-lines job list, each local or on an fsspec
URL (docs/batch.md has the rules and the record format).  Results: ROOT/NAME/ (mesh2d, mesh3d, track)
or ROOT/NAME.hdm (encode), written atomically (ROOT a folder or an fsspec URL: each result written on
its worker, then uploaded); the log ROOT/batch.jsonl (status ok / failed / skipped, error line,
seconds, peak memory, nodes per level, bits per node).  Needs dask: pip install 'hdmesh[batch]'.
"""


def register(sub) -> None:
    from hdmesh.batch.manifest import COMMANDS

    p = sub.add_parser("batch", help="run many mesh2d / mesh3d / encode / track jobs on Dask workers",
                       description=__doc__, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("manifest", nargs="+", metavar="MANIFEST",
                   help="folder, glob, files, or a CSV / JSON-lines job list (.csv, .jsonl, .json)")
    p.add_argument("-o", "--output", required=True, metavar="ROOT",
                   help="folder for the results and batch.jsonl, or an fsspec URL (s3://bucket/run, "
                        "file:///shared/run)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the local cluster (default: the CPU count); with --scheduler: "
                        "wait for N workers")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use an existing Dask cluster (tcp://host:port)")
    p.add_argument("--memory-limit", metavar="SIZE",
                   help="memory limit of each local worker (e.g. 2GiB; default 'auto': the RAM shared out)")
    p.add_argument("--resume", action="store_true",
                   help="skip jobs whose results are complete and valid (and unchanged), redo the rest")
    p.add_argument("--encode", action="store_true", help="also encode every mesh2d / mesh3d result (ROOT/NAME.hdm)")
    for cmd in COMMANDS:
        p.add_argument(f"--{cmd}-args", metavar="ARGS", default=None, dest=f"{cmd}_args",
                       help=f"options put before every {cmd} job's own (one string: --{cmd}-args='--a 1 --b')")
    p.add_argument("--dry-run", action="store_true", help="list the jobs and their command lines; run nothing")
    p.add_argument("--json", action="store_true",
                   help="print the log records (JSON lines), then the summary as one JSON line {\"batch\": {...}}")
    p.add_argument("--progress", action="store_true", help="show progress on stderr even when not a TTY")
    p.set_defaults(func=run)


def checker():
    """``check(argv)``: the parser's verdict on one job's command line, as a one-line OptionError."""
    from hdmesh.cli.command import build_parser
    from hdmesh.errors import OptionError

    parser = build_parser()

    def check(argv):
        if argv and argv[0] == "batch":
            raise OptionError("a batch job cannot be a batch")
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                parser.parse_args(list(argv))
        except SystemExit as exc:
            lines = [ln for ln in err.getvalue().splitlines() if ": error: " in ln]
            if lines:
                raise OptionError(lines[-1].split(": error: ", 1)[1]) from None
            raise OptionError("-h/--help is not a job option" if exc.code == 0 else "bad options") from None

    return check


class _Display:
    """done / failed / skipped with an ETA on stderr (hdmesh.cli.progress); the dashboard's address always."""

    def __init__(self, mode, quiet: bool = False):
        self.mode = None if quiet else mode
        self.quiet = quiet
        self.bar = None

    def __call__(self, ev) -> None:
        from hdmesh.cli.progress import Progress

        if ev.record is None:
            if ev.dashboard and not self.quiet:  # where to watch the workers, as soon as they are up
                print(f"hdmesh batch: dashboard: {ev.dashboard}", file=sys.stderr, flush=True)
            self.bar = Progress("hdmesh batch", total=ev.total, unit="jobs", mode=self.mode)
            return
        self.bar.update(ev.done - self.bar.n, note=f"{ev.ok} ok, {ev.failed} failed, {ev.skipped} skipped")
        if ev.done >= ev.total:
            self.bar.close()


def _options(args) -> dict:
    from hdmesh.batch.manifest import COMMANDS
    from hdmesh.errors import OptionError

    out = {}
    for cmd in COMMANDS:
        text = getattr(args, f"{cmd}_args")
        if text is None:
            continue
        try:
            out[cmd] = shlex.split(text)
        except ValueError as exc:
            raise OptionError(f"--{cmd}-args {text!r}: {exc}") from None
    return out


def run(args) -> int:
    from hdmesh.batch import plan, read_manifest, run_batch
    from hdmesh.cli.command import main
    from hdmesh.errors import ManifestError, OptionError

    jobs = read_manifest(args.manifest, options=_options(args), encode=args.encode)
    check = checker()
    if args.dry_run:
        from hdmesh.batch.store import open_store

        store = open_store(args.output)
        root = store.root
        for job in jobs:
            try:
                check(job.argv(root))
            except OptionError as exc:
                raise ManifestError(f"{job.source}: {job.command}: {exc}") from None
        _, skipped = plan(jobs, store, resume=args.resume)
        for job in jobs:
            mark = "skip" if job.name in skipped else "run "
            print(f"{mark} {job.name}\thdmesh {shlex.join(job.argv(root))}")
        print(f"hdmesh batch: {len(jobs)} jobs, {len(jobs) - len(skipped)} to run, {len(skipped)} to skip "
              f"(--dry-run: nothing ran)")
        return 0
    from hdmesh.cli.progress import mode

    result = run_batch(jobs, args.output, main=main, check=check, workers=args.workers, scheduler=args.scheduler,
                       memory_limit=args.memory_limit, resume=args.resume,
                       progress=_Display(mode(args), quiet=bool(getattr(args, "quiet", False))))
    for rec in result.records:
        if rec["status"] == "failed":
            print(f"hdmesh batch: failed: {rec['name']}: {rec['error']}", file=sys.stderr)
    for name, why in result.combined.items():
        if why:
            print(f"hdmesh batch: {name}: {why}", file=sys.stderr)
    failed = result.failed
    if args.json:
        for rec in result.records:
            print(json.dumps(rec, sort_keys=True))
        # the last line: the batch's summary (no "name" key, so a reader of job records tells it apart)
        print(json.dumps({"batch": {"jobs": len(result.records), "ok": len(result.ok), "failed": len(failed),
                                    "skipped": len(result.skipped), "seconds": round(result.seconds, 3),
                                    "workers": result.workers, "root": result.root, "log": result.log,
                                    "scheduler": result.scheduler, "dashboard": result.dashboard,
                                    "exit_code": result.exit_code}}, sort_keys=True))
    line = (f"hdmesh batch: {len(result.records)} jobs: {len(result.ok)} ok, {len(failed)} failed, "
            f"{len(result.skipped)} skipped in {result.seconds:.1f} s on {result.workers} worker"
            f"{'s' if result.workers != 1 else ''} -> {result.root} (log {result.log})")
    if failed:
        line += f"; failed: {', '.join(failed[:10])}{', ...' if len(failed) > 10 else ''}"
    print(line, file=sys.stderr if args.json else sys.stdout)
    return result.exit_code
