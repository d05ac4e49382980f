"""One line on stderr when a command must compile kernels, instead of a silent wait.

numba compiles a kernel on its first use and caches it on disk; a cache hit fires no compile event,
so the line appears exactly when a compile happens (a first run, a new numba, an edited source),
once per process, and only where progress is shown (a terminal, ``--progress``, ``-v``; never ``-q``).  ``hdmesh warmup`` compiles
everything ahead of time.
"""

from __future__ import annotations

import sys

#: rough cold cost of each command on a 2-core machine (bench/bench_first_run.py measures it)
ESTIMATE_S = {"mesh2d": 25, "mesh3d": 40, "encode": 25, "decode": 20, "track": 25, "demo": 110, "info": 5}

_INSTALLED = []


def install(command: str, *, show: bool, stream=None) -> None:
    """Print the notice the first time numba compiles in this process (when ``show``)."""
    if not show or _INSTALLED or command == "warmup":
        return
    from numba.core import event

    estimate = ESTIMATE_S.get(command)

    class _Notice(event.Listener):
        done = False

        def on_start(self, ev):
            if not self.done:
                self.done = True
                about = f", about {estimate} s" if estimate else ""
                try:  # the stream of this moment (a test may have swapped sys.stderr); never break a compile
                    from hdmesh.cli.progress import write  # lifts a progress bar that is shown

                    write(f"hdmesh: compiling kernels (first run only{about}; 'hdmesh warmup' does it ahead)",
                          stream=stream if stream is not None else sys.stderr)
                except (OSError, ValueError):
                    pass

        def on_end(self, ev):
            pass

    listener = _Notice()
    event.register("numba:compile", listener)
    _INSTALLED.append(listener)
