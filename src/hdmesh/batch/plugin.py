"""The worker plugin of a batch (imported only where ``distributed`` is installed and a batch runs)."""

from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin

from hdmesh.batch.worker import STAGES, preload

__all__ = ["Preload"]


class Preload(WorkerPlugin):
    """Import the stages a job uses, and the command's module, once per worker process, when it starts.

    ``command_module`` is the module of the command's ``main`` (``"hdmesh.cli.command"``); the
    seconds it took are in each job's record (``preload_s``).
    """

    name = "hdmesh-batch-preload"

    def __init__(self, command_module: str | None = None):
        self.command_module = command_module

    def setup(self, worker):
        preload(STAGES + ((self.command_module,) if self.command_module else ()))
