"""Run every benchmark in bench/ (``python bench/run_all.py [--quick]``).

Each ``bench_*.py`` is standalone and prints ratios against baselines timed in
the same run (absolute times on shared machines mislead); this runs them one
after another in fresh interpreters so one's memory does not skew another's.
"""

from __future__ import annotations

import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
ORDER = ["bench_kernel2d", "bench_kernel3d", "bench_hierarchy2d", "bench_hierarchy3d", "bench_codec", "bench_video",
         "bench_track", "bench_first_run"]


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    found = {p.stem: p for p in HERE.glob("bench_*.py")}
    names = [n for n in ORDER if n in found] + sorted(set(found) - set(ORDER))
    status = 0
    for name in names:
        print(f"\n######## {name} {' '.join(argv)}", flush=True)
        rc = subprocess.call([sys.executable, str(found[name]), *argv])
        if rc != 0:
            print(f"######## {name} exited with status {rc}", flush=True)
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
