"""Progress bars on stderr (tqdm), off for short runs and when asked."""
from __future__ import annotations

import contextlib
import sys

PROGRESS_MIN_STEPS = 5000  # shorter runs show no progress bar by default


class _NoBar:
    """What a disabled bar does: nothing (and tqdm is not imported: start-up time)."""

    def update(self, n=1):
        pass

    def set_postfix_str(self, s="", refresh=True):
        pass

    def close(self):
        pass


@contextlib.contextmanager
def progress_bar(total: int, desc: str, enabled: bool = True, unit: str = "step"):
    if enabled:
        from tqdm import tqdm
        bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, leave=False,
                   mininterval=0.5, dynamic_ncols=True)
    else:
        bar = _NoBar()
    try:
        yield bar
    finally:
        bar.close()
