"""A run's time histories read back from its ``simulate --output FILE.npz``, defensively.

``compare`` and ``animate`` read these files; whatever a file holds (empty, truncated, not a
zip, pickled arrays, a ``t`` that is a scalar or of another length than a signal, NaN), the
reader gives one ParameterError naming the file and what is wrong, never an exception from
inside numpy.
"""
from __future__ import annotations

import numpy as np

from ..util.errors import ParameterError


def read_run(path, what: str, signals=None, min_samples: int = 2):
    """(t, {name: array}) of the saved run ``path``: every array, or only ``signals`` (all of
    which must be there). ``t`` must be 1-d, finite, increasing, of at least ``min_samples``,
    and each signal of its length and finite. ``what`` starts the messages (the command)."""
    from pathlib import Path
    if Path(path).suffix.lower() != ".npz":
        raise ParameterError(f"{what}: {path} is not a run's .npz; save the run with 'simulate "
                             "--output FILE.npz' (a .csv output holds the histories but not the "
                             "vehicle it was run with)")
    try:
        with np.load(path, allow_pickle=False) as d:
            names = list(d.files)
            if "t" not in names:
                raise ParameterError(f"{what}: {path}: missing the time 't'; it is not a run saved with "
                                     "'simulate --output FILE.npz'")
            missing = [n for n in (signals or ()) if n not in names]
            if missing:
                import difflib
                saved = sorted(set(names) - {"t", "units", "inputs_json"})
                close = difflib.get_close_matches(missing[0], saved, n=3)
                raise ParameterError(
                    f"{what}: no signal {missing[0]!r} in the run {path}"
                    + (f"; did you mean {', '.join(close)}?" if close else
                       f" (it has {', '.join(saved[:8])}{', ...' if len(saved) > 8 else ''})"))
            keep = signals if signals is not None else [n for n in names if n not in ("t", "units", "inputs_json")]
            t = np.asarray(d["t"], float)
            data = {n: np.asarray(d[n], float) for n in keep}
            extra = {n: d[n] for n in ("units", "inputs_json") if n in names}
    except ParameterError:
        raise
    except Exception as exc:     # empty, truncated, not a zip, object arrays, text in a signal
        raise ParameterError(f"{what}: cannot read {str(path)!r} as a run saved with 'simulate "
                             f"--output FILE.npz' ({type(exc).__name__}: {exc})") from None
    if t.ndim != 1 or t.size < min_samples:
        raise ParameterError(f"{what}: {path}: 't' must be a list of at least {min_samples} times, "
                             f"has shape {t.shape}")
    if not np.isfinite(t).all() or (np.diff(t) <= 0).any():
        raise ParameterError(f"{what}: {path}: the times 't' must be finite and increase")
    for n, y in data.items():
        if y.shape != t.shape:
            raise ParameterError(f"{what}: {path}: signal {n!r} has shape {y.shape}, 't' {t.shape}")
        if not np.isfinite(y).all():
            raise ParameterError(f"{what}: {path}: signal {n!r} holds NaN or infinite values")
    return t, data, extra
