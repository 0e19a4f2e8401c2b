"""An exclusive lock on a file itself, not on its name.

``lock_file(path)`` opens ``path`` (made if missing) for appending and takes an exclusive
``flock`` on that open file. The lock belongs to the file (its inode), so every name of it
counts: a symlink, a hard link or a relative path reach the same lock, and there is no separate
``.lock`` file whose removal would let a second holder in. The system releases the lock when
the holder ends, even by SIGKILL. Processes forked by the holder share it (same open file).

A file replaced by ``os.replace`` between our ``open`` and our ``flock`` is a new inode that
the name now means: the lock is taken again on it, so a lock is never held on a file that its
name no longer reaches.
"""
from __future__ import annotations

import os
from pathlib import Path

try:
    import fcntl
except ImportError:                     # not POSIX: no lock (the file is still opened)
    fcntl = None


class FileLocked(OSError):
    """Another process holds the lock; ``holder`` is its pid when the system says (else None)."""

    def __init__(self, path, holder: int | None):
        super().__init__(f"{path} is locked" + (f" by process {holder}" if holder else ""))
        self.holder = holder


def lock_file(path, attempts: int = 10):
    """``path`` opened unbuffered for appending (and reading), with an exclusive lock on the file itself (the
    lock ends with the returned file). Raises FileLocked if another process holds it, OSError
    if the file cannot be opened or locked."""
    for _ in range(attempts):
        f = open(path, "a+b", buffering=0)
        if fcntl is None:
            return f
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise FileLocked(path, lock_holder(path)) from None
        except OSError:
            f.close()
            raise
        if _same_file(path, os.fstat(f.fileno())):
            return f
        f.close()                       # replaced meanwhile: lock what the name means now
    raise OSError(f"{path} kept being replaced while it was being locked")


def _same_file(path, st) -> bool:
    try:
        now = os.stat(path)
    except OSError:
        return False
    return (now.st_dev, now.st_ino) == (st.st_dev, st.st_ino)


def lock_holder(path) -> int | None:
    """The pid holding a ``flock`` on the file ``path`` names (Linux, from /proc/locks), or None
    if none holds it or the system does not say."""
    try:
        st = os.stat(path)
        table = Path("/proc/locks").read_text()
    except OSError:
        return None
    want = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    for line in table.splitlines():
        fields = line.split()
        # "1: FLOCK  ADVISORY  WRITE 1234 08:01:5678 0 EOF"; waiters are marked "->"
        if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5] == want:
            try:
                return int(fields[4])
            except ValueError:
                return None
    return None
