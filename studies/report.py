"""Tables the studies write next to their plots, the conditions their wall times were measured
under, and their ``--quick`` option (a helper module of the studies, not a study).

The studies are run as ``python -m studies.<name> --help``; ``python -m studies.report`` lists
them (``study_names``: every module or package of ``studies`` that runs as a script, found in
the package itself, so the list cannot fall behind it).
"""
from __future__ import annotations

import os
import pkgutil
import platform
from pathlib import Path

# modules of the package that are not studies: this helper, the RL helper, a deprecated alias
HELPERS = ("report", "rl", "suspension_tradeoffs")


def study_names() -> list[str]:
    """The studies: modules with a ``__main__`` block and packages with a ``__main__`` module."""
    root = Path(__file__).parent
    out = []
    for info in pkgutil.iter_modules([str(root)]):
        if info.name in HELPERS:
            continue
        path = root / info.name / "__main__.py" if info.ispkg else root / f"{info.name}.py"
        if path.exists() and (info.ispkg or '__name__ == "__main__"' in path.read_text(encoding="utf-8")):
            out.append(info.name)
    return sorted(out)


def markdown_table(rows: list[dict], keys: list[str], digits: int = 4) -> str:
    """A Markdown table of ``rows`` (dicts) over columns ``keys``; floats to ``digits``
    significant digits, everything else as str."""
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        out.append("| " + " | ".join(f"{r[k]:.{digits}g}" if isinstance(r[k], float) else str(r[k])
                                     for k in keys) + " |")
    return "\n".join(out) + "\n"


def machine() -> str:
    """The conditions a wall time was measured under: the cores and the load average (1 min)
    when it is read, which says how much other work shared them."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{os.cpu_count()} cores ({platform.machine()}), load average {load:.1f}"


def parse_with_quick(ap, argv, quick: dict):
    """``ap.parse_args(argv)`` with a ``--quick`` flag that makes ``quick`` ({dest: value}) the
    defaults: a check run of the whole study, in which options given explicitly still apply."""
    ap.add_argument("--quick", action="store_true",
                    help="check run: the defaults become " + ", ".join(f"{k}={v}" for k, v in quick.items())
                    + " (options given explicitly still apply)")
    if ap.parse_known_args(argv)[0].quick:
        ap.set_defaults(**quick)
    return ap.parse_args(argv)


if __name__ == "__main__":
    import argparse
    argparse.ArgumentParser(prog="python -m studies.report", description=__doc__).parse_args()
    print("studies (python -m studies.<name> --help):", ", ".join(study_names()))
