"""Parameter sweeps: cases run in parallel (local processes or Dask), stored as they finish, resumable.

A case is a plain dict of inputs: scenario fields (speed_kmh, duration, dt, seed, motor, track,
irregularity, discard, rotor_speed, ...), ``params`` (symbol overrides) and ``engine``. Its key is
a hash of those inputs, so the same case is never run twice: each finished case is appended to a
JSON-lines store (one record per line, flushed at once) and skipped when the sweep runs again,
which is how a killed sweep resumes without losing or redoing anything. A case that failed is
run again on the next sweep (its failure stays in the store as a record of what happened).

    python -m studies.sweep --param Km1 --values 1e5 1e6 1e7 --store out/sweep.jsonl [--dask local]
    python -m studies.sweep --param Km1 --values 1e6 4e6 --param speed_kmh --values 200 300 \
        --set Mm=600 --motor elastic --irregularity german-high --store out/grid.jsonl

Several ``--param NAME --values ...`` pairs make a grid (every combination); NAME is a parameter
symbol (Km1, Cm2, ...) or a scenario field (speed_kmh, seed, irregularity_scale, ...). The
scenario options of ``mbs simulate`` (--set, --irregularity, --motor, --track, --discard,
--engine, ...) set the base case the grid varies, so a sweep can run on one's own vehicle.

Executors: local processes (``workers``, default all cores), ``dask="local"`` for an embedded
LocalCluster, or ``dask="tcp://host:8786"`` (or the address in $MBS_DASK_SCHEDULER or the
``scheduler`` key of ``~/.config/mbs/dask.json``) for a Dask distributed cluster.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import json
import os
import sys
from pathlib import Path

from tqdm import tqdm



def scenario_of(case: dict):
    """The Scenario a case describes: every Scenario field it names (JSON lists back to tuples)
    and its parameter overrides; the other keys (engine, labels) are not the scenario's."""
    import dataclasses

    from mbs import Parameters, Scenario

    def frozen(v):
        return tuple(frozen(x) for x in v) if isinstance(v, (list, tuple)) else v

    names = {f.name for f in dataclasses.fields(Scenario)} - {"params"}
    kw = {k: frozen(v) for k, v in case.items() if k in names}
    params = dict(case.get("params", {}))
    if case.get("mount", "viscous") == "viscous":
        return Scenario(params=Parameters().replace(**params), **kw)
    from mbs.physics import mounts                 # a mount's own variables (eta1, ...) and
    own = {k: params.pop(k) for k in list(params) if k in mounts.MOUNT_ONLY}   # its Cm1, Cm2
    p, _ = mounts.apply(case["mount"], Parameters().replace(**params), own,
                        case.get("mount_reference", mounts.DEFAULT_REFERENCE),
                        case.get("mount_model", "viscous"))
    return Scenario(params=p, **kw)


def normalise(v):
    """A case value as plain JSON types: numpy scalars and arrays to Python numbers and lists,
    tuples to lists (so that np.int64(1) and 1 give one key, and every case can be stored)."""
    import numpy as np
    if isinstance(v, dict):
        return {str(k): normalise(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [normalise(x) for x in v]
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v


def case_key(case: dict) -> str:
    return hashlib.sha1(json.dumps(normalise(case), sort_keys=True, default=str).encode()).hexdigest()[:16]


def run_case(case: dict) -> dict:
    """Simulate one case; returns its record (inputs, metrics, wall time) or the error."""
    from mbs import simulate
    case = normalise(case)
    rec = {"key": case_key(case), "case": case, "mbs_version": package_version()}
    try:
        sc = scenario_of(case)
        res = simulate(sc, engine=case.get("engine", "newmark"), progress=False)
        rec.update(metrics=res.metrics(), wall_time_s=res.wall_time_s)
    except Exception as exc:  # a failed case is a result too; the sweep goes on
        rec["error"] = f"{type(exc).__name__}: {exc}"
    return rec


def package_version() -> str:
    from mbs.util.kernel_cache import package_version as version
    return version()


class StoreError(RuntimeError):
    """The store cannot be used (not writable, a folder, or in use by another sweep)."""


def prune_store(path, keep) -> int:
    """Rewrite the store with only the records whose key is in ``keep``; returns how many went.

    Holds the store's lock while it rewrites (StoreError if a sweep holds it). The rewrite is a
    new file put in place atomically, under the name a symlink points to; a store with other hard
    links is left as it is (a warning says so), since the new file would split them into two
    stores."""
    from mbs.util.fileio import atomic_write
    p = Path(path)
    if not p.exists():
        return 0
    p = p.resolve()
    lock = _lock_store(p)
    try:
        links = os.fstat(lock.fileno()).st_nlink
        if links > 1:
            print(f"warning: {p}: not pruned, the store has {links - 1} other hard link"
                  f"{'s' * (links > 2)} that would keep the old records", file=sys.stderr)
            return 0
        kept, dropped = [], 0
        for line in p.read_bytes().splitlines():
            try:
                key = json.loads(line.decode("utf-8"))["key"]
            except (ValueError, KeyError, TypeError, IndexError):
                key = None
            if isinstance(key, str) and key in keep:
                kept.append(line)
            else:
                dropped += 1
        try:
            with atomic_write(p, "wb") as f:
                f.write(b"".join(line + b"\n" for line in kept))
        except OSError as exc:
            raise StoreError(f"the store {str(path)!r} could not be pruned ({exc}); it is "
                             "unchanged") from None
        return dropped
    finally:
        lock.close()


def record_checksum(rec: dict) -> str:
    """The checksum of a record: SHA-256 (16 hex digits) of its canonical JSON without the
    ``checksum`` key, so that a changed digit anywhere in it (a metric, the case) is seen."""
    body = {k: v for k, v in rec.items() if k != "checksum"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:16]


def _is_record(rec) -> bool:
    return (isinstance(rec, dict) and isinstance(rec.get("key"), str)
            and isinstance(rec.get("case"), dict) and ("metrics" in rec or "error" in rec))


def load_store(path) -> dict:
    """Records already finished, by key. Lines that are not records (a torn last line from a
    kill, text that is not UTF-8 or not JSON, JSON that is not a record) are skipped, with one
    warning naming them; records made by another mbs version are kept, with a warning."""
    out = {}
    p = Path(path)
    if not p.exists():
        return out
    from mbs.util.fileio import check_input
    check_input(p, "--store")           # a FIFO would block the reader forever
    lines = p.read_bytes().splitlines()
    bad, versions, changed, unsigned = [], set(), [], 0
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        torn = False
        try:
            rec = json.loads(line.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            rec, torn = None, n == len(lines)  # a torn last line is what a kill leaves: no news
        if not _is_record(rec):
            if not torn:
                bad.append(n)
            continue
        if "checksum" not in rec:
            unsigned += 1               # a record of an mbs before checksums: reused as it is
        elif rec["checksum"] != record_checksum(rec):
            changed.append(n)           # changed since written: computed again
            continue
        versions.add(rec.get("mbs_version"))
        out[rec["key"]] = rec
    if changed:
        shown = ", ".join(map(str, changed[:10])) + (" ..." if len(changed) > 10 else "")
        print(f"warning: {p}: {len(changed)} record{'s' * (len(changed) > 1)} (line {shown}) "
              "changed since written (checksum mismatch); computed again", file=sys.stderr)
    if unsigned:
        print(f"warning: {p}: {unsigned} record{'s' * (unsigned > 1)} without a checksum (an "
              "older mbs); reused unverified", file=sys.stderr)
    if bad:
        shown = ", ".join(map(str, bad[:10])) + (" ..." if len(bad) > 10 else "")
        print(f"warning: {p}: skipped {len(bad)} line{'s' * (len(bad) > 1)} that {'are' if len(bad) > 1 else 'is'} "
              f"not a sweep record (line {shown})", file=sys.stderr)
    other = versions - {package_version()}
    if other:
        names = ", ".join(sorted(str(v) if v else "unrecorded" for v in other))
        print(f"warning: {p}: some records were computed by mbs {names}, not {package_version()}; "
              "they are reused as they are (delete the store to compute them again)", file=sys.stderr)
    return out


def _end_torn_line(store) -> None:
    """A kill during a write can leave a partial last line; end it so new records start clean.
    ``store`` is the locked store (``_lock_store``)."""
    size = os.fstat(store.fileno()).st_size
    if size:
        store.seek(size - 1)                    # opened for appending: writes still go to the end
        if store.read(1) != b"\n":
            _write(store, b"\n")


def _append(store, rec) -> dict:
    """One record as one line, written with a single write to the locked store and fsynced: a
    kill leaves at most a torn last line, which load_store skips."""
    rec = normalise(rec)
    rec = {**{k: v for k, v in rec.items() if k != "checksum"}, "checksum": record_checksum(rec)}
    _write(store, (json.dumps(rec) + "\n").encode())
    return rec


def _write(store, data: bytes) -> None:
    try:
        view = memoryview(data)
        while view:                             # a write to a regular file is whole but for a full disk
            view = view[store.write(view):]
        os.fsync(store.fileno())
    except OSError as exc:                      # a full disk: one line; resume is exact
        raise StoreError(f"the store {store.name!r} cannot be written ({exc.strerror or exc}); "
                         "the finished cases are kept, run the sweep again to resume") from None


def _check_same_file(path, store) -> None:
    """StoreError if the name ``path`` no longer reaches the open, locked ``store`` (deleted,
    renamed or replaced while the sweep runs): records written on would be in no file by that
    name, and a second sweep on it would lock another file."""
    try:
        st = os.stat(path)
    except OSError:
        st = None
    own = os.fstat(store.fileno())
    if st is None or (st.st_dev, st.st_ino) != (own.st_dev, own.st_ino):
        raise StoreError(f"the store {str(path)!r} was {'deleted' if st is None else 'replaced'} "
                         "while the sweep ran; stopped (the records since it went are lost with "
                         "the old file); run the sweep again to compute them into the store")


def check_store_apart(store, inputs) -> None:
    """Refuses a store that is one of the sweep's input files ((option, path), compared by
    device and inode, so also through links): appending records would destroy the input."""
    from mbs import ParameterError
    from mbs.util.fileio import same_file
    for option, path in inputs:
        if same_file(store, path):
            raise ParameterError(f"--store {str(store)!r} is the input {option} {str(path)!r}: "
                                 "the sweep's records would be written into it; give the store "
                                 "another name")


def _check_store(path) -> None:
    """Refuse, before any work, a store that cannot be written, or whose folder cannot (the
    store is rewritten in place by ``prune_store`` through a temporary file next to it)."""
    from mbs.util.fileio import writable_folder
    p = Path(path)
    if p.is_dir():
        raise StoreError(f"the store {str(p)!r} is a folder; give a file name (e.g. {p / 'sweep.jsonl'})")
    why = writable_folder(p.resolve().parent)
    if why:
        raise StoreError(f"the store {str(p)!r} cannot be written: its folder is not writable ({why})")


def _lock_store(path):
    """The store opened for appending, with an exclusive lock on the file itself for the sweep's
    life (``mbs.util.filelock``): whatever name reaches the file (a symlink, a hard link, another
    relative path), a second sweep on it is refused, so each case is run and stored once. The
    system releases the lock when the process ends, even by kill -9."""
    from mbs.util.filelock import FileLocked, lock_file
    try:
        return lock_file(path)
    except FileLocked as exc:
        raise StoreError(f"the store {str(path)!r} is in use by another sweep"
                         f"{f' (process {exc.holder})' if exc.holder else ''}; wait for it to end "
                         "or use another store") from None
    except OSError as exc:
        raise StoreError(f"the store {str(path)!r} cannot be written: {exc}") from None


def store_holder(path) -> int | None:
    """The pid of the sweep holding the store ``path`` (Linux), else None."""
    from mbs.util.filelock import lock_holder
    return lock_holder(path)


def dask_address(dask: str | None) -> str | None:
    """The scheduler to use: the argument, else $MBS_DASK_SCHEDULER, else ~/.config/mbs/dask.json."""
    if dask:
        return dask
    if os.environ.get("MBS_DASK_SCHEDULER"):
        return os.environ["MBS_DASK_SCHEDULER"]
    cfg = Path.home() / ".config" / "mbs" / "dask.json"
    if cfg.exists():
        try:
            address = json.loads(cfg.read_text()).get("scheduler")
            if address is None or isinstance(address, str):
                return address
            raise TypeError(f"'scheduler' must be a string, got {address!r}")
        except (OSError, ValueError, AttributeError, TypeError) as exc:
            raise StoreError(f"{cfg}: not a JSON object with a 'scheduler' address ({exc}); "
                             "fix or delete it") from None
    return None


POOL_RESTARTS = 3           # times a pool whose worker died is restarted before giving up


def run_sweep(cases: list[dict], store, workers: int | None = None, dask: str | None = None,
              progress: bool = True, desc: str = "sweep") -> list[dict]:
    """Run the cases not yet in ``store``; return the records of all cases, in case order.

    Raises StoreError before any work if the store cannot be written or another sweep holds
    it. A killed pool worker restarts the pool (up to POOL_RESTARTS times) and the unfinished
    cases run again; pool workers end when this process dies."""
    cases = [normalise(c) for c in cases]
    _check_store(store)
    lock = _lock_store(store)
    try:
        _end_torn_line(lock)
        done = load_store(store)
        todo, seen = [], {k for k, rec in done.items() if "error" not in rec}   # failures are retried
        for c in cases:
            k = case_key(c)
            if k not in seen:
                todo.append(c)
                seen.add(k)
        bar = tqdm(total=len(cases), initial=len(cases) - len(todo), desc=desc, file=sys.stderr,
                   disable=not progress)

        def finished(rec):
            _check_same_file(store, lock)
            rec = _append(lock, rec)
            done[rec["key"]] = rec
            bar.update()

        address = dask_address(dask)
        try:
            if todo and address:
                _run_dask(todo, finished, address, workers)
            elif todo and (workers or os.cpu_count() or 1) > 1 and len(todo) > 1:
                _run_pool(todo, finished, workers or os.cpu_count())
            else:
                for c in todo:
                    finished(run_case(c))
        finally:
            bar.close()
    finally:
        lock.close()
    return [done[case_key(c)] for c in cases]


def _worker_init(parent: int) -> None:
    """In each pool worker: end with the parent (Linux: the kernel sends SIGKILL when it dies;
    elsewhere a thread polls the parent's pid), and leave Ctrl-C to the parent."""
    import signal
    import threading
    import time
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            PR_SET_PDEATHSIG = 1
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):
            pass

    def watch():
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(0.5)
    if os.getppid() != parent:                 # the parent died before the line above
        os._exit(1)
    threading.Thread(target=watch, daemon=True).start()


def _run_pool(todo, finished, workers) -> None:
    """Local processes; a pool broken by a dead worker (the OOM killer, kill -9) is restarted and
    the cases not yet finished run again, up to POOL_RESTARTS times."""
    from concurrent.futures.process import BrokenProcessPool
    pending = {case_key(c): c for c in todo}
    for attempt in range(POOL_RESTARTS + 1):
        pool = cf.ProcessPoolExecutor(max_workers=min(workers, len(pending)),
                                      initializer=_worker_init, initargs=(os.getpid(),))
        try:
            futures = [pool.submit(run_case, c) for c in pending.values()]
            for fut in cf.as_completed(futures):
                rec = fut.result()
                pending.pop(rec["key"], None)
                finished(rec)
            pool.shutdown()
            return
        except BrokenProcessPool:
            pool.shutdown(wait=False, cancel_futures=True)
            if attempt == POOL_RESTARTS:
                break
            print(f"warning: a sweep worker died (killed, perhaps by the out-of-memory killer); "
                  f"restarting the pool for the {len(pending)} unfinished case"
                  f"{'s' * (len(pending) != 1)} (restart {attempt + 1} of {POOL_RESTARTS})",
                  file=sys.stderr)
        except BaseException:                  # Ctrl-C or an error here: no worker outlives us
            for proc in list((pool._processes or {}).values()):
                proc.kill()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    for c in pending.values():
        finished({"key": case_key(c), "case": c, "mbs_version": package_version(),
                  "error": f"WorkerDied: a pool worker died {POOL_RESTARTS + 1} times with this "
                           "case unfinished (out of memory?)"})


def _run_dask(todo, finished, address, workers):
    import threading

    from dask.distributed import Client, LocalCluster, as_completed
    cluster = None
    if address == "local":
        # the local workers share the terminal's process group: a Ctrl-C reaches them as well,
        # and their logs of being interrupted are noise (a case's own error is in its record)
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
        cluster = LocalCluster(n_workers=workers or os.cpu_count(), threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout="10s")
        except Exception as exc:             # OSError, TimeoutError, ValueError (a bad address)
            raise StoreError(f"could not reach the Dask scheduler at {address!r}: {exc}") from None
    import logging
    quiet = logging.getLogger("distributed.client")   # its reconnect tracebacks; we say it in a line
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)
    stop = threading.Event()
    left = [len(todo)]

    def watch_workers():
        """Say so when no worker is connected: the sweep would otherwise wait without a word."""
        said = False
        while not stop.wait(5.0):
            try:
                n = len(client.scheduler_info().get("workers", {}))
            except Exception:
                n = None
            if n == 0 and not said:
                print(f"waiting: no Dask worker is connected to {address}; {left[0]} case"
                      f"{'s' * (left[0] != 1)} wait for one", file=sys.stderr)
            said = n == 0
    threading.Thread(target=watch_workers, daemon=True).start()
    try:
        futures = [client.submit(run_case, c, pure=False) for c in todo]
        try:
            for fut in as_completed(futures):
                rec = fut.result()
                left[0] -= 1
                finished(rec)
        except KeyboardInterrupt:
            logging.getLogger("distributed").setLevel(logging.CRITICAL)   # the shutdown's noise
            raise
        except Exception as exc:
            if type(exc).__name__ in ("CancelledError", "FutureCancelledError") or isinstance(exc, OSError):
                raise StoreError(f"the Dask scheduler at {address} went away ({type(exc).__name__}); "
                                 f"{left[0]} case{'s' * (left[0] != 1)} unfinished: the finished ones "
                                 "are stored, run the sweep again to resume") from None
            raise
    finally:
        stop.set()
        client.close()
        if cluster is not None:
            cluster.close()
        quiet.setLevel(level)


def one_at_a_time(base: dict, param: str, values) -> list[dict]:
    """Cases varying one parameter, the others at the base values."""
    return [{**base, "params": {**base.get("params", {}), param: float(v)}} for v in values]


MAX_CASES = 100_000        # a grid beyond this is a mistake (days of runs, a store of GBs)

# scenario fields a sweep axis may name, with the type their values take
SCENARIO_AXES = {"speed_kmh": float, "duration": float, "dt": float, "seed": int,
                 "irregularity_scale": float, "rotor_speed": float, "discard": float,
                 "n_sleepers": int, "n_modes": int, "carbody_modes": int}


def grid(base: dict, axes) -> list[dict]:
    """Cases over every combination of the axes [(name, values), ...], the first axis varying
    slowest; a name is a parameter symbol (into ``params``) or a field of SCENARIO_AXES. One
    axis of parameter symbol gives the cases ``one_at_a_time`` gives."""
    import itertools
    import math

    from mbs import ParameterError, Parameters
    from mbs.physics.mounts import MOUNT_ONLY
    names = [n for n, _ in axes]
    for n in names:
        if (n not in SCENARIO_AXES and n not in Parameters.symbols()
                and not (base.get("mount", "viscous") != "viscous" and n in MOUNT_ONLY)):
            raise ParameterError(f"--param {n!r}: not a parameter symbol ({', '.join(Parameters.symbols())}) "
                                 f"nor a scenario field ({', '.join(SCENARIO_AXES)})")
    if len(set(names)) != len(names):
        raise ParameterError(f"--param: each name once, got {names}")
    n = math.prod(len(values) for _, values in axes)
    if n > MAX_CASES:
        raise ParameterError(f"--values: the grid has {n:,} cases ({' x '.join(str(len(v)) for _, v in axes)}), "
                             f"more than {MAX_CASES:,}; sweep fewer values or split the grid")
    for name, values in axes:
        if SCENARIO_AXES.get(name) is int:
            odd = [v for v in values if not float(v).is_integer()]
            if odd:
                raise ParameterError(f"--param {name}: the values must be integers, got {odd[0]!r}")
    cases = []
    for combo in itertools.product(*(values for _, values in axes)):
        case = {**base, "params": dict(base.get("params", {}))}
        for n, v in zip(names, combo):
            if n in SCENARIO_AXES:
                case[n] = SCENARIO_AXES[n](v)
            else:
                case["params"][n] = float(v)
        if not case["params"]:
            del case["params"]
        cases.append(case)
    return cases


def check_cases(cases: list[dict]) -> None:
    """Refuse, before any work, cases that cannot run (unknown symbol or engine, bad values)."""
    from mbs import ParameterError, engines
    for c in cases:
        engines.get(c.get("engine", "newmark"))   # an unknown name: refused, naming the engines
        try:
            scenario_of(c)
        except ParameterError:
            raise
        except Exception as exc:                  # a value of the wrong type: one clear line too
            raise ParameterError(f"{type(exc).__name__}: {exc}") from None


def _parser() -> argparse.ArgumentParser:
    from mbs.physics.contact import TREADS
    from mbs.excitation.irregularity import IRREGULARITY_OPTIONS
    from mbs.engines import names as engine_names
    from mbs.physics.track import TRACK_OPTIONS
    from mbs.physics.mounts import MOUNT_ONLY, MOUNTS
    from mbs.physics.rubber import MOUNT_MODELS
    from mbs.physics.vehicle import CARBODY_OPTIONS, MOTOR_OPTIONS, ROTOR_OPTIONS

    class Formatter(argparse.ArgumentDefaultsHelpFormatter):
        def _get_help_string(self, action):      # no "(default: None)" where there is none
            if action.required or action.default is None or action.default == []:
                return action.help
            return super()._get_help_string(action)

    ap = argparse.ArgumentParser(prog="python -m studies.sweep", formatter_class=Formatter,
                                 description="Run a parameter sweep (one axis or a grid) and store "
                                             "the records.")
    ap.add_argument("--param", action="append", required=True, metavar="NAME",
                    help="what to vary: a parameter symbol (Km1, Cm2, Kpz, ...) or a scenario "
                         f"field ({', '.join(SCENARIO_AXES)}); repeat with --values for a grid")
    ap.add_argument("--values", type=float, nargs="+", action="append", required=True,
                    help="the values of the --param before it (SI; km/h for speed_kmh)")
    ap.add_argument("--store", required=True, help="JSON-lines store of the records")
    ap.add_argument("--speed", type=float, default=250.0, help="train speed (km/h)")
    ap.add_argument("--duration", type=float, default=5.0,
                    help="simulated time per case (s); shorter than simulate's 10 s: a sweep "
                         "runs many cases")
    ap.add_argument("--seed", type=int, default=None, help="irregularity realisation (default 0)")
    ap.add_argument("--engine", default="newmark", choices=engine_names(),
                    help="simulation engine; not simulate's exudyn: Newmark solves the same "
                         "model ~25 times faster, which a sweep of many cases needs")
    # the scenario options of `mbs simulate`; left out of the cases unless given, so that the
    # keys of stores written before stay the same
    ap.add_argument("--preset", default=None, metavar="NAME",
                    help="base vehicle/track preset, as simulate's (default paper-2020)")
    ap.add_argument("--params", action="append", default=[], metavar="FILE",
                    help="parameter file(s) over the preset, as simulate's (repeatable)")
    ap.add_argument("--set", action="append", default=[], metavar="SYMBOL=VALUE",
                    help="base parameter override (repeatable), e.g. --set Mm=600")
    ap.add_argument("--profile", default=None, metavar="FILE",
                    help="measured track profile instead of the random one, as simulate's")
    ap.add_argument("--profile-start", type=float, default=None, metavar="X",
                    help="track position (m) of the profile's first sample, as simulate's")
    ap.add_argument("--dt", type=float, default=None, metavar="S",
                    help="time step (s), default 5e-4 (time-domain engines)")
    ap.add_argument("--track", choices=TRACK_OPTIONS, default=None, help="default: ballasted")
    ap.add_argument("--irregularity", choices=IRREGULARITY_OPTIONS, default=None,
                    help="default: german-low at >= 250 km/h, german-high below")
    ap.add_argument("--wavelengths", type=float, nargs=2, default=None, metavar=("MIN", "MAX"),
                    help="irregularity wavelength band (m), default 1 80")
    ap.add_argument("--irregularity-scale", type=float, default=None, metavar="S",
                    help="multiplies the random profile, default 1")
    ap.add_argument("--motor", choices=MOTOR_OPTIONS, default=None, help="default: elastic")
    ap.add_argument("--motor-rotor", choices=ROTOR_OPTIONS, default=None,
                    help="default: lumped (the paper's); separate: the rotor on its bearings "
                         "(needed to sweep Kbr, Mr, B0, ...)")
    ap.add_argument("--mount-model", choices=MOUNT_MODELS, default=None,
                    help="the motor hangers, as `mbs simulate --mount-model`: viscous (default) "
                         "or hysteretic (rubber with the loss factors eta1, eta2, docs/mounts.md)")
    ap.add_argument("--mount", choices=MOUNTS, default=None,
                    help="motor mount technology, as `mbs simulate --mount` (default viscous); "
                         "with elastomer or hydraulic, --param may also be eta1, eta2, Ch1, Ch2")
    ap.add_argument("--mount-set", action="append", default=[], metavar="VAR=VALUE",
                    help=f"a variable of the --mount ({', '.join(MOUNT_ONLY)}); repeatable")
    ap.add_argument("--mount-reference", default=None, metavar="pitch|bounce|HZ",
                    help="omega_ref of the elastomer's equivalent damping (default pitch)")
    ap.add_argument("--tread", choices=TREADS, default=None, help="default: worn")
    ap.add_argument("--carbody", choices=CARBODY_OPTIONS, default=None, help="default: rigid")
    ap.add_argument("--carbody-modes", type=int, default=None, metavar="N",
                    help="bending modes of a flexible car body, default 2")
    ap.add_argument("--rotor-speed", type=float, default=None, metavar="RAD_PER_S",
                    help="default 392 rad/s at 200 km/h, proportional to speed")
    ap.add_argument("--discard", type=float, default=None, metavar="S",
                    help="leading seconds left out of the statistics, default 0 as in `mbs "
                         "simulate` (the environment and the design search use min(0.5 s, "
                         "duration / 4))")
    ap.add_argument("--workers", type=int, default=None,
                    help="local processes, at least 1 (default: all cores)")
    ap.add_argument("--dask", default=None, help="'local' or a scheduler address")
    return ap


def base_case(args) -> dict:
    """The case every grid point starts from: the given scenario options only."""
    from mbs import ParameterError, Parameters
    from mbs.physics.parameters import parse_assignments
    base = {"speed_kmh": args.speed, "duration": args.duration,
            "seed": 0 if args.seed is None else args.seed, "engine": args.engine}
    if args.profile is not None:
        if args.seed is not None:
            raise ParameterError("--seed: --profile replaces the random profile, so no "
                                 "realisation is drawn; leave it out")
        del base["seed"]
        base["profile"] = str(Path(args.profile).resolve())
    elif args.profile_start is not None:
        raise ParameterError("--profile-start: places a measured profile (--profile), and none "
                             "is given; leave it out")
    from mbs import engines
    if args.seed is not None and engines.get(args.engine).seed_free:
        raise ParameterError(f"--seed: the {args.engine} engine's result does not depend on the "
                             "realisation (the expected value over all of them); leave it out")
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers must be at least 1, got {args.workers}")
    for name in ("dt", "track", "irregularity", "irregularity_scale", "motor", "tread", "carbody",
                 "carbody_modes", "rotor_speed", "discard", "profile_start", "motor_rotor",
                 "mount_model"):
        if getattr(args, name) is not None:
            base[name] = getattr(args, name)
    if args.wavelengths is not None:
        base["wavelengths"] = list(args.wavelengths)
    if args.carbody_modes is not None and args.carbody != "flexible":
        raise ParameterError("--carbody-modes applies to --carbody flexible only")
    if args.preset is not None or args.params:
        # the preset and files as the values they give, so that each stored case says its
        # vehicle in full (and a file edited later does not change what a resumed case ran)
        from mbs.physics.paramfiles import load
        defaults = Parameters().as_dict()
        given = load(args.preset, args.params, warn=False).params.as_dict()
        base["params"] = {k: v for k, v in given.items() if v != defaults[k]}
    if args.set:
        try:
            base.setdefault("params", {}).update(
                {k: float(v) for k, v in parse_assignments(args.set).items()})
        except ValueError as exc:               # ParameterError, or a value that is no number
            raise ParameterError(f"--set: {exc}") from None
    mount = args.mount or "viscous"
    losses = set(base.get("params", {})) | set(args.param or ())
    if (args.mount_model == "hysteretic" and mount == "viscous"
            and not losses & {"eta1", "eta2"}):
        raise ParameterError("--mount-model hysteretic: no case gives the hangers a loss factor "
                             "(eta1, eta2 by --set or --param, or --mount elastomer|hydraulic), "
                             "so the rubber would be the viscous model; leave it out")
    if mount == "viscous" and (args.mount_set or args.mount_reference is not None):
        raise ParameterError("--mount-set, --mount-reference: apply to --mount elastomer or "
                             "hydraulic only; leave them out")
    if mount != "viscous":
        damping = [k for k in ("Cm1", "Cm2") if k in parse_assignments(args.set)]
        if damping:
            raise ParameterError(f"--set {', '.join(damping)}: with --mount {mount} the damping "
                                 "follows from the loss factors; leave it out")
        params = base.setdefault("params", {})
        for k in ("Cm1", "Cm2"):            # a preset's or file's damping: the mount's replaces it
            params.pop(k, None)
        try:
            params.update({k: float(v) for k, v in parse_assignments(args.mount_set).items()})
        except ValueError as exc:
            raise ParameterError(f"--mount-set: {exc}") from None
        reference = args.mount_reference
        try:
            reference = float(reference)
        except (TypeError, ValueError):
            pass
        base["mount"] = mount
        if reference is not None:
            base["mount_reference"] = reference
    return base


def mount_defaults(base: dict, axes) -> dict:
    """The mount's own variables (eta1, ..., Ch2) that neither the base case nor a swept axis
    gives: mbs.physics.mounts.apply takes the base design's for them, which the sweep states."""
    from mbs import Parameters
    from mbs.physics import mounts
    if base.get("mount", "viscous") == "viscous":
        return {}
    given = set(base.get("params", {})) | set(axes)
    return {k: v for k, v in mounts.base_design(base["mount"], Parameters()).items()
            if k in mounts.MOUNT_ONLY and k not in given}


def main(argv=None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    if len(args.param) != len(args.values):
        ap.error(f"give one --values list after each --param ({len(args.param)} --param, "
                 f"{len(args.values)} --values)")
    from mbs import ParameterError
    try:
        check_store_apart(args.store, [("--params", f) for f in args.params or ()]
                          + [("--profile", args.profile)] * (args.profile is not None))
        base = base_case(args)
        cases = grid(base, list(zip(args.param, args.values)))
        check_cases(cases)
        held = mount_defaults(base, args.param)
        if held:
            print(f"note: --mount {base['mount']}: not given by --mount-set or --param, so the "
                  f"base design's {', '.join(f'{k} {v:g}' for k, v in held.items())} in every "
                  f"case (mbs.physics.mounts.BASE_VALUES)", file=sys.stderr)
        recs = run_sweep(cases, args.store, args.workers, args.dask)
    except (ParameterError, StoreError) as exc:  # bad values exit 2, as `mbs simulate`'s do
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        n = len(load_store(args.store))
        print(f"interrupted: {n} finished case{'s' * (n != 1)} kept in {args.store}; run the same "
              "command again to resume", file=sys.stderr)
        return 130
    cols = ("motor1_z_acc_rms", "motor1_pitch_acc_rms", "motor1_clearance_rms")
    print(" ".join(f"{n:>12s}" for n in args.param) + " "
          + " ".join(f"{c:>22s}" for c in cols) + "  error")
    for r in recs:
        m = r.get("metrics") or {}
        point = " ".join(f"{(r['case'][n] if n in SCENARIO_AXES else r['case']['params'][n]):12.6g}"
                         for n in args.param)
        vals = " ".join(f"{m[c]:22.6g}" if c in m else f"{'-':>22s}" for c in cols)
        print(f"{point} {vals}  {r.get('error', '')}")
    failed = sum("error" in r for r in recs)
    if failed:
        print(f"{failed} of {len(recs)} cases failed (kept in {args.store}; a rerun retries them)",
              file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
