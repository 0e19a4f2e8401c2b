"""Ctrl-C while the command line is still loading its libraries.

The first 0.3-0.6 s of ``mbs ...`` import numpy, numba and scipy. A KeyboardInterrupt raised
inside those imports gives a traceback from deep inside them, or worse, is turned by an
extension module into an ImportError. Nothing has been written yet, so the command line ends at
once instead: ``quit_on_ctrl_c()`` (called by the package when it is the command line, before
the heavy imports) makes Ctrl-C print "interrupted" and exit 130; ``restore()`` (called by the
command line's ``main`` when everything is loaded) gives Ctrl-C back to Python, whose
KeyboardInterrupt the command line handles (its outputs are written atomically). A process that
ignores SIGINT (started in the background by a shell) keeps ignoring it.
"""
from __future__ import annotations

import os
import signal


def _quit(signum, frame):
    os.write(2, b"interrupted\n")
    os._exit(130)


def quit_on_ctrl_c() -> None:
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _quit)


def restore() -> None:
    if signal.getsignal(signal.SIGINT) is _quit:
        signal.signal(signal.SIGINT, signal.default_int_handler)
