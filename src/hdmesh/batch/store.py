"""Where a batch keeps its results and its log: a local folder, or any fsspec URL (:func:`open_store`).

Both kinds answer the same questions for :mod:`hdmesh.batch.runner`: the log (read, append a
record, rewrite), what a killed run left (:meth:`clean_stale`), whether a job's result is complete
(:meth:`output_state`, ``--resume``), its figures, and the combining of segmented ``track`` jobs.

* :class:`LocalStore`: ROOT a folder (local or mounted, shared by the workers): the log appended and
  flushed to disk per job, ``ROOT/.batch.lock`` held for the run (:mod:`hdmesh.batch.records`).
* :class:`RemoteStore`: ROOT an fsspec URL (``s3://bucket/run``, ``file:///shared/run``): the
  workers upload each result (:mod:`hdmesh.batch.upload`); the log is kept here and written whole to
  ``ROOT/batch.jsonl`` at most every ``FLUSH_S`` seconds and at the end (an object store cannot
  append).  A killed batch so loses at most the last seconds of log records, never a result:
  ``--resume`` judges results by what is on ROOT (each folder's ``.hdmesh-manifest.json`` and the files
  it lists), so those jobs are skipped.  A ``file://`` ROOT is locked as a local one; other URLs have
  no lock (object stores have none), so two batches must not write one such ROOT at the same time
  (the user's rule, not enforced).
"""

from __future__ import annotations

import os
import posixpath
import time

from hdmesh.batch import records as _records
from hdmesh.batch.remote import is_url
from hdmesh.errors import OptionError, OutputRefusedError, ReadError, WriteError

__all__ = ["open_store", "root_of", "LocalStore", "RemoteStore", "FLUSH_S"]

#: a URL ROOT's log is rewritten at most this often during a run (and at its end)
FLUSH_S = 2.0


def root_of(root) -> str:
    """The canonical ROOT: an absolute path, or the URL without a trailing ``/``."""
    raw = os.fspath(root)
    return raw.rstrip("/") if is_url(raw) else os.path.abspath(raw)


def open_store(root):
    """:class:`RemoteStore` for a URL, else :class:`LocalStore` (nothing is created until :meth:`check`)."""
    raw = os.fspath(root)
    if raw == "":
        raise OptionError("-o: the batch's output folder is empty; name a folder")
    return RemoteStore(raw) if is_url(raw) else LocalStore(raw)


class LocalStore:
    remote = False

    def __init__(self, root):
        self.raw = os.fspath(root)
        self.root = root_of(root)

    def join(self, name) -> str:
        return os.path.join(self.root, name)

    def check(self) -> None:
        path, raw = self.root, self.raw
        if os.path.lexists(path) and not os.path.isdir(path):
            raise OutputRefusedError(f"-o {raw}: exists and is not a folder")
        try:
            os.makedirs(path, exist_ok=True)
        except OSError as exc:
            raise WriteError(f"-o {raw}: cannot create it ({exc.strerror or exc})") from None
        if not os.access(path, os.W_OK):
            raise WriteError(f"-o {raw}: cannot write there")

    def lock(self, stack) -> None:
        """Hold ``root/.batch.lock`` for the run: two batches writing one folder would undo each other."""
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return
        fh = stack.enter_context(open(os.path.join(self.root, ".batch.lock"), "a"))
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise OutputRefusedError(f"-o {self.root}: another batch is writing there now") from None

    def read_log(self) -> dict:
        return _records.read_log(self.root)

    def append(self, rec) -> None:
        _records.append_record(self.root, rec)

    def write_log(self, recs) -> None:
        _records.write_log(self.root, recs)

    def clean_stale(self, names) -> list:
        return _records.clean_stale(self.root, names)

    def output_state(self, command, output):
        return _records.output_state(command, output)

    def figures(self, command, output) -> dict:
        return _records.figures(command, output)

    def combine(self, jobs, done) -> dict:
        from hdmesh.batch import segments

        return segments.combine(self.root, jobs, done)


class RemoteStore:
    remote = True

    def __init__(self, root):
        self.raw = os.fspath(root)
        self.root = root_of(root)
        self._recs = []
        self._flushed = 0.0

    def join(self, name) -> str:
        return f"{self.root}/{name}"

    def _fs(self):
        from hdmesh.batch.upload import url_fs

        try:
            return url_fs(self.root)
        except (ValueError, ImportError) as exc:
            raise OptionError(f"-o {self.raw}: fsspec cannot open it ({exc})") from None

    def check(self) -> None:
        fs, path = self._fs()
        try:
            if fs.exists(path) and not fs.isdir(path):
                raise OutputRefusedError(f"-o {self.raw}: exists and is not a folder")
            fs.makedirs(path, exist_ok=True)
        except OptionError:
            raise
        except Exception as exc:  # noqa: BLE001 - any filesystem's error: one line
            raise WriteError(f"-o {self.raw}: cannot create it ({type(exc).__name__}: {exc})") from None

    def lock(self, stack) -> None:
        """A ``file://`` ROOT is locked as a local one; other URLs have no lock (module docstring)."""
        from fsspec.implementations.local import LocalFileSystem

        fs, path = self._fs()
        if isinstance(fs, LocalFileSystem):
            LocalStore(path).lock(stack)

    def read_log(self) -> dict:
        fs, path = self._fs()
        try:
            data = fs.cat_file(posixpath.join(path, _records.LOG_NAME))
        except FileNotFoundError:
            return {}
        except Exception as exc:  # noqa: BLE001 - any filesystem's error: one line
            raise ReadError(f"-o {self.raw}: cannot read its {_records.LOG_NAME} ({type(exc).__name__}: {exc})") \
                from None
        return _records.parse_log(data.decode("utf-8", errors="replace").splitlines())

    def _flush(self) -> None:
        from hdmesh.batch.upload import put_bytes

        try:
            put_bytes(self.join(_records.LOG_NAME), _records.log_text(self._recs).encode("utf-8"))
        except Exception as exc:  # noqa: BLE001 - any filesystem's error: one line
            raise WriteError(f"-o {self.raw}: cannot write its {_records.LOG_NAME} ({type(exc).__name__}: {exc})") \
                from None
        self._flushed = time.monotonic()

    def append(self, rec) -> None:
        self._recs.append(rec)
        if time.monotonic() - self._flushed >= FLUSH_S:
            self._flush()

    def write_log(self, recs) -> None:
        self._recs = list(recs)
        self._flush()

    def clean_stale(self, names) -> list:
        from hdmesh.batch.upload import remove

        fs, path = self._fs()
        removed = []
        plain, inner = _records.segment_groups(names)
        for folder, tails in [(path, plain + [_records.LOG_NAME])] + \
                [(posixpath.join(path, g), t) for g, t in sorted(inner.items())]:
            wanted = tuple(f".{n}.{k}-" for n in tails for k in ("tmp", "old"))
            try:
                entries = fs.ls(folder, detail=False)
            except FileNotFoundError:
                continue
            for e in entries:
                if posixpath.basename(e.rstrip("/")).startswith(wanted):
                    remove(fs, e)
                    removed.append(fs.unstrip_protocol(e) if hasattr(fs, "unstrip_protocol") else e)
        return removed

    def output_state(self, command, output):
        from hdmesh.batch.upload import remote_output_state

        try:
            return remote_output_state(command, output, _records.summary_problem)
        except Exception as exc:  # noqa: BLE001 - unreadable: redo it
            return f"cannot read it ({type(exc).__name__}: {exc})"

    def figures(self, command, output) -> dict:
        from hdmesh.batch.upload import remote_figures

        return remote_figures(command, output, _records.figures_of)

    def combine(self, jobs, done) -> dict:
        """Each segmented group combined in a local copy, then its combined files uploaded (the manifest last)."""
        import shutil
        import tempfile

        from hdmesh.batch import segments
        from hdmesh.batch.upload import MANIFEST_NAME, download, put_bytes, remove, url_fs
        from hdmesh.video.segments import STREAM_NAME

        out = {}
        for name in segments.groups(jobs):
            mine = [j for j in jobs if j.segment and j.segment[0] == name]
            url = self.join(name)
            work = tempfile.mkdtemp(prefix="hdmesh-combine-")
            try:
                ok = all(done.get(j.name, {}).get("status") in ("ok", "skipped") for j in mine)
                if ok:
                    download(url, os.path.join(work, name))
                else:
                    os.makedirs(os.path.join(work, name))
                why = segments.combine(work, mine, done)[name]
                fs, path = url_fs(url)
                if why is None:
                    for f in ("summary.json", STREAM_NAME, MANIFEST_NAME):
                        with open(os.path.join(work, name, f), "rb") as fh:
                            put_bytes(f"{url}/{f}", fh.read())
                else:
                    for f in ("summary.json", STREAM_NAME):
                        remove(fs, posixpath.join(path, f))
                out[name] = why
            except Exception as exc:  # noqa: BLE001 - any filesystem's error: that group only
                out[name] = f"combining the segments failed: {type(exc).__name__}: {exc}"
            finally:
                shutil.rmtree(work, ignore_errors=True)
        return out
