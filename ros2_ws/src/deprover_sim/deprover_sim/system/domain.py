"""A ROS domain id that no other process on this machine holds (exclusive lock file per id)."""
from __future__ import annotations

import fcntl
import os
import time
from pathlib import Path

LOCK_DIR = Path(os.environ.get('DEPROVER_DOMAIN_LOCK_DIR', '/tmp/deprover-ros-domains'))
DOMAIN_IDS = range(1, 102)   # Fast DDS port arithmetic: ids up to 101 are valid everywhere


class DomainLease:
    """Hold an exclusive domain id until `release()` (or process exit)."""

    def __init__(self, ids: range = DOMAIN_IDS) -> None:
        LOCK_DIR.mkdir(parents=True, exist_ok=True)
        start = (os.getpid() * 7 + int(time.monotonic_ns() // 1000)) % len(ids)
        for i in range(len(ids)):
            domain = ids[(start + i) % len(ids)]
            fd = os.open(LOCK_DIR / f'{domain}.lock', os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            self.domain_id = domain
            self._fd = fd
            return
        raise RuntimeError(f'no free ROS domain id in {ids} (locks in {LOCK_DIR})')

    def release(self) -> None:
        if self._fd >= 0:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = -1
