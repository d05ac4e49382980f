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
#: whether the command running now shows the notice: the listener lives as long as the process, a later
#: command in it (a test, a batch worker's next job) that shows no progress must not get the line
_SHOW = [False]


def install(command: str, *, show: bool, stream=None) -> None:
    """Print the notice the first time numba compiles in this process (when ``show``)."""
    _SHOW[0] = show and command != "warmup"
    if not _SHOW[0] or _INSTALLED:
        return
    from numba.core import event

    estimate = ESTIMATE_S.get(command)

    class _Notice(event.Listener):
        done = False

        def on_start(self, ev):
            if not self.done and _SHOW[0]:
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
