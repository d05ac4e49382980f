"""Many hdmesh jobs at once, on Dask: ``hdmesh batch MANIFEST -o ROOT``.

* :func:`read_manifest` ``(sources, *, options=None, encode=False) -> tuple[Job, ...]``: the jobs
  of a folder, a glob, files, a CSV or a JSON-lines list, local or on fsspec URLs (``docs/batch.md``);
* :func:`run_batch` ``(manifest, root, *, main, ...) -> BatchResult``: every job through the real
  command line in Dask worker processes (a local cluster on 127.0.0.1, or ``scheduler=ADDRESS``),
  one result per job under ``root`` (a folder, or an fsspec URL the workers upload to), the log
  ``root/batch.jsonl``, ``resume`` to skip finished jobs;
* :func:`plan`: which jobs a resumed batch runs; :func:`read_log`: the log, one record per job.

Needs ``dask[distributed]`` (``pip install 'hdmesh[batch]'``), imported when a batch runs.
"""

from hdmesh.batch.manifest import COMMANDS, Job, read_manifest
from hdmesh.batch.records import read_log
from hdmesh.batch.runner import BatchResult, Progress, plan, run_batch

__all__ = ["run_batch", "read_manifest", "read_log", "plan", "Job", "BatchResult", "Progress", "COMMANDS"]
