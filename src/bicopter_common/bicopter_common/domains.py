"""Exclusive ``ROS_DOMAIN_ID`` leases: every test run and every isolated launch on one machine
gets a domain of its own (a lock file per domain id, held while the lease lasts)."""

import fcntl
import os
from pathlib import Path
import tempfile

# machine-wide whatever TMPDIR says (the suite sets its own): every test run on the host leases here
DOMAIN_LOCK_DIR = Path('/tmp' if os.path.isdir('/tmp') else tempfile.gettempdir(),
                       'bicopter-ros-domains')
DOMAIN_RANGE = range(110, 231)


class DomainLease:
    """An exclusive ``ROS_DOMAIN_ID`` for this process until :meth:`release`."""

    def __init__(self):
        DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
        start = os.getpid() % len(DOMAIN_RANGE)
        ids = list(DOMAIN_RANGE)
        for domain in ids[start:] + ids[:start]:
            f = open(DOMAIN_LOCK_DIR / f'{domain}.lock', 'w')
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.close()
                continue
            self.domain_id = domain
            self._file = f
            return
        raise RuntimeError('no free ROS domain id for the test')

    def release(self):
        fcntl.flock(self._file, fcntl.LOCK_UN)
        self._file.close()
