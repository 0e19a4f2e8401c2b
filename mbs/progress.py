"""Progress bars on stderr (tqdm), off for short runs and when asked."""
from __future__ import annotations

import contextlib
import sys

from tqdm import tqdm


@contextlib.contextmanager
def progress_bar(total: int, desc: str, enabled: bool = True, unit: str = "step"):
    bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, disable=not enabled,
               leave=False, mininterval=0.5, dynamic_ncols=True)
    try:
        yield bar
    finally:
        bar.close()
