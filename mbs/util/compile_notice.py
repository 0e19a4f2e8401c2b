"""A line on stderr when numba compiles the engines' kernels, so a first run is not silent.

numba compiles a kernel only when its on-disk cache has no entry for it (a fresh install, a
changed kernel source, another numba or CPU); later runs load the compiled code in well under a
second. The notice listens to numba's "numba:compile" event, which numba broadcasts only when it
compiles (a cache hit loads without it): it does not depend on where the cache lives.
"""
from __future__ import annotations

import contextlib
import sys
import time

# Whole first run on 2 cores, measured with an empty cache (the range covers an idle and a
# loaded machine); the kernels are compiled once per engine.
FIRST_RUN_SECONDS = {"newmark": "15-20", "spectral": "15-20", "exudyn": "30-45"}

_announced: set = set()


@contextlib.contextmanager
def compile_notice(engine: str, stream=None):
    """Within the block, the first compilation of a kernel prints, once per engine and process,
    "compiling the engine's kernels (first run only, about N s)" and, at the end of the block,
    how long the block took."""
    if engine in _announced:
        yield
        return
    from numba.core import event
    stream = stream or sys.stderr
    started = []

    class Listener(event.Listener):
        def on_start(self, ev):
            if not started:
                started.append(time.perf_counter())
                _announced.add(engine)
                print(f"compiling the {engine} engine's kernels (first run only, about "
                      f"{FIRST_RUN_SECONDS.get(engine, '15-45')} s); they are cached for "
                      f"later runs", file=stream, flush=True)

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", Listener()):
        yield
    if started:
        print(f"kernels compiled and cached; this run took {time.perf_counter() - started[0]:.0f} s",
              file=stream, flush=True)
