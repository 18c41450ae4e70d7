"""``python -m snowmap.bench.run_phases OUT.json ARGS...``: ``snowmap ARGS...`` with the
wall time of each phase of its run written to ``OUT.json``.

Run by figure 2 of the benchmarks in a process of its own, so that its start-up (the
interpreter, the imports, the numba cache load) is timed as a user's run. The phases are
those of :func:`snowmap.engine.run.run_scenario` in the order they run, taken from
wrappers around the functions it calls (nothing in snowmap is changed by them): seconds
from the start of the process to the run, opening and checking the inputs, up to the
first window computed (the kernels loaded), the windows (reading, kernels, the summary,
their tiles encoded and stored on the writer threads), the wait for the last windows'
writes, the summary document, Fig. 5 and the run's documents, and the commit (its wait
for the COGs being finished, their checks, fsync, links).
"""

from __future__ import annotations

import json
import os
import sys
import time

EPOCH = time.time()  # before the imports below: they are the start-up being timed


def _process_start() -> float:
    """The epoch second this process started (Linux: /proc; elsewhere this script's start)."""
    try:
        with open("/proc/self/stat") as stat:
            ticks = int(stat.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as uptime:
            booted = time.time() - float(uptime.read().split()[0])
        return booted + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return EPOCH


def main(out: str, argv: list[str]) -> int:
    from snowmap import cli
    from snowmap.engine import run
    from snowmap.io.write import OutputSet
    from snowmap.plots import maps

    marks: dict[str, float] = {"start": min(_process_start(), EPOCH)}

    def mark(name):
        marks.setdefault(name, time.time())

    def timed(func, before, after):
        def call(*args, **kw):
            mark(before)
            try:
                return func(*args, **kw)
            finally:
                mark(after)
        return call

    engine = run.engine

    def timed_engine(name):
        compute_windows = engine(name)

        def windows(*args):
            for item in compute_windows(*args):
                mark("first window")
                yield item
        return windows

    run.open_scene = timed(run.open_scene, "run", "inputs open")
    run.engine = timed_engine
    maps.plot_fig5 = timed(maps.plot_fig5, "fig5 start", "fig5")  # imported by the run itself
    OutputSet.rasters_written = timed(OutputSet.rasters_written, "windows", "rasters written")
    OutputSet.__exit__ = timed(OutputSet.__exit__, "commit", "committed")
    sys.argv = ["snowmap", *argv]
    code = cli.main()  # as the console script calls it (the whole process is the run's)
    mark("end")
    with open(out, "w") as f:
        json.dump({k: v - marks["start"] for k, v in marks.items()}, f)
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2:]))
