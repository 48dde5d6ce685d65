"""ROS domain ids held by lock files, so that runs, `play` and anything else that joins a domain
never share one by accident.

Each domain id has a lock file /tmp/siad-sim-domains/ID.lock; a process holds the domain while it
holds an exclusive flock on it (released when the process ends, however it ends).
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from ..errors import ConfigurationError, SiadSimError

DOMAIN_RANGE = range(50, 102)
"""Domains of automatic runs. ROS 2 advises 0-101 on Linux (higher ids map to UDP ports in the
ephemeral range); 1-49 are left to tests and users that pin a domain (--ros-domain)."""
LOCK_DIRECTORY = Path("/tmp/siad-sim-domains")


class DomainLock:
    """Holds a ROS domain id for this process: one lock file per domain under LOCK_DIRECTORY.

    WANTED: that domain (ConfigurationError naming --ros-domain if another process holds it);
    None: the first free one of DOMAIN_RANGE, starting at a place given by the process id.
    """

    def __init__(self, wanted: int | None = None, pool: range = DOMAIN_RANGE, tag: str = ""):
        """POOL: the ids to choose from when WANTED is None; TAG: a prefix of the lock file's
        name, for a holder that must not exclude runs (tests hold "test-ID.lock" and may
        still start a run with --ros-domain ID)."""
        LOCK_DIRECTORY.mkdir(exist_ok=True)
        start = os.getpid() % len(pool)
        candidates = (
            [wanted] if wanted is not None else [pool[(start + i) % len(pool)] for i in range(len(pool))]
        )
        for domain in candidates:
            handle = open(LOCK_DIRECTORY / f"{tag}{domain}.lock", "w")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            self.domain, self._handle = domain, handle
            return
        if wanted is not None:
            raise ConfigurationError(
                f"--ros-domain {wanted}: another siad-sim run holds it; accepted is a free domain id"
            )
        raise SiadSimError(f"no free ROS domain in {pool.start}-{pool.stop - 1}")

    def release(self):
        self._handle.close()
