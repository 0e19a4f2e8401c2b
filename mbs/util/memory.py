"""How much memory a new allocation of this process can get.

The least of: the system's MemAvailable; the headroom under the process's address-space limit
(``ulimit -v``, RLIMIT_AS, less the address space already mapped); the headroom under the memory
limit of its cgroup and of every cgroup above it (v2 ``memory.max`` less ``memory.current``; v1
``memory.limit_in_bytes`` less ``memory.usage_in_bytes``). A container or a batch job usually
limits memory by the cgroup or by ulimit, not by the machine's free memory, and an allocation
beyond either fails (MemoryError) or is killed (the cgroup's out-of-memory killer) part-way.
"""
from __future__ import annotations

import os
from pathlib import Path

_V1_UNLIMITED = 1 << 60       # v1 writes about 2^63 for "no limit"


def available_memory() -> int | None:
    """Bytes a new allocation can get (module docstring), None if nothing is known."""
    known = [b for b in (_mem_available(), _address_space_headroom(), cgroup_headroom())
             if b is not None]
    return max(0, min(known)) if known else None


def _mem_available() -> int | None:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _address_space_headroom() -> int | None:
    try:
        import resource
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):
        return None
    if soft == resource.RLIM_INFINITY:
        return None
    return soft - (_status_kib("VmSize") or 0) * 1024


def _status_kib(field: str) -> int | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return None


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    if text == "max":
        return None
    try:
        return int(text)
    except ValueError:
        return None


def cgroup_headroom(proc_cgroup: str | None = None, root: Path = Path("/sys/fs/cgroup")) -> int | None:
    """Least headroom under the memory limits of this process's cgroups (None: no limit known).
    ``proc_cgroup`` is the text of /proc/self/cgroup (read when None)."""
    if proc_cgroup is None:
        try:
            proc_cgroup = Path("/proc/self/cgroup").read_text()
        except OSError:
            return None
    room = []
    for line in proc_cgroup.splitlines():
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, rel = parts
        if controllers == "":                               # v2
            base, files = root, ("memory.max", "memory.current")
        elif "memory" in controllers.split(","):            # v1
            base, files = root / "memory", ("memory.limit_in_bytes", "memory.usage_in_bytes")
        else:
            continue
        rel = Path(rel.lstrip("/"))
        # the cgroup and every one above it (in a container the mount's root is its own cgroup)
        for folder in [base / rel, *(base / up for up in rel.parents)]:
            limit = _read_int(folder / files[0])
            if limit is not None and limit < _V1_UNLIMITED:
                room.append(limit - (_read_int(folder / files[1]) or 0))
    return min(room) if room else None
