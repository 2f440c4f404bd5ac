"""Compiled kernels: numba's ``njit`` with an on-disk cache that is safe to edit around.

``@kernel`` compiles a plain-Python function (floats, tuples, float64 arrays; ``math`` only) with
numba on its first call and caches the machine code on disk, so a later process loads it instead
of compiling again (docs/tuning.md gives the times). The function stays an ordinary Python
function in its source: it is the one implementation, compiled.

The cache differs from numba's ``cache=True`` in two ways:

- **what makes it stale**: numba checks only the file that defines a function, so a kernel would
  keep stale machine code after an edit of a helper it calls from another file. Here the stamp is
  the hash of every file in :data:`KERNEL_SOURCES` (the files that hold kernels and the helpers
  they call): an edit of any of them recompiles everything once.
- **where it lives**: numba's own order — ``$NUMBA_CACHE_DIR`` if set, else ``__pycache__`` next
  to the source (an editable or colcon install), else the user's cache directory
  (``~/.cache/numba``, a read-only install) — and when none of them is writable the kernels are
  compiled in memory at every start (a warning says so) instead of failing.

``NUMBA_DISABLE_JIT=1`` runs every kernel as plain Python (slow; for debugging).
"""

import functools
import hashlib
from importlib.util import find_spec
import os
from pathlib import Path
import warnings

import numba
from numba.core import caching

#: Files whose content is part of every kernel's cache stamp, as (package, module).
KERNEL_SOURCES = (
    ('bicopter_common', 'jit'),
    ('bicopter_common', 'rotations'),
    ('bicopter_common', 'board_units'),
    ('bicopter_sim', 'rigid_body'),
    ('bicopter_sim', 'actuators'),
    ('bicopter_sim', 'wind'),
    ('bicopter_sim', 'testbed'),
    ('bicopter_sim', 'layout'),
    ('bicopter_sim', 'plant_kernel'),
    ('bicopter_sim', 'mpu6050_kernel'),
    ('bicopter_sim', 'period_kernel'),
    ('bicopter_estimation', 'quaternion'),
    ('bicopter_estimation', 'input_checks'),
    ('bicopter_estimation', 'period'),
    ('bicopter_estimation', 'stamp_clock'),
    ('bicopter_estimation', 'quaternion_filter'),
    ('bicopter_estimation', 'complementary'),
    ('bicopter_estimation', 'multiwii'),
    ('bicopter_estimation', 'estimator_kernel'),
    ('bicopter_control', 'pid'),
    ('bicopter_control', 'mixer'),
    ('bicopter_control', 'altitude'),
    ('bicopter_bringup', 'tuning.compiled'),
)

#: numba options of every kernel: no fast-math, so results equal the interpreted code's bit for
#: bit (no reassociation, no fused multiply-add); no reference counting (numba's ``_nrt=False``):
#: a kernel never allocates an array (scratch arrays come from Python, which owns every array
#: for the whole call), so the atomic increments and decrements numba puts around each array
#: passed to a call are pure cost — in the plant's substep they were a fifth of the time. A
#: kernel that allocates fails to compile ("NRT required but not enabled").
OPTIONS = {'nogil': True, 'error_model': 'numpy', '_nrt': False}


@functools.lru_cache(maxsize=None)
def sources_stamp():
    """SHA-256 (hex) of the files of :data:`KERNEL_SOURCES`, in order."""
    h = hashlib.sha256()
    for package, module in KERNEL_SOURCES:
        try:
            spec = find_spec(f'{package}.{module}')
        except ModuleNotFoundError:  # the package is not installed: none of its kernels run
            spec = None
        h.update(f'{package}.{module}\0'.encode())
        if spec is not None and spec.origin and os.path.exists(spec.origin):
            with open(spec.origin, 'rb') as f:
                h.update(f.read())
    return h.hexdigest()


class _StampMixin:
    def get_source_stamp(self):
        return sources_stamp()


class _UserProvided(_StampMixin, caching.UserProvidedCacheLocator):
    pass


class _InTree(_StampMixin, caching.InTreeCacheLocator):
    pass


class _UserWide(_StampMixin, caching.UserWideCacheLocator):
    pass


class _Impl(caching.CompileResultCacheImpl):
    _locator_classes = [_UserProvided, _InTree, _UserWide]


class _Cache(caching.FunctionCache):
    _impl_class = _Impl


_uncached = []


def kernel(fn):
    """``fn`` compiled with numba (lazily, on its first call), cached as described above."""
    dispatcher = numba.njit(**OPTIONS)(fn)
    if not hasattr(dispatcher, 'py_func'):  # NUMBA_DISABLE_JIT: the plain function
        return dispatcher
    try:
        dispatcher._cache = _Cache(fn)
    except RuntimeError:  # no writable cache directory anywhere
        if not _uncached:
            warnings.warn('bicopter: no writable cache directory for the compiled kernels '
                          '(set NUMBA_CACHE_DIR): they are compiled at every start', stacklevel=2)
        _uncached.append(fn.__qualname__)
    return dispatcher


def cache_directory(dispatcher):
    """Where ``dispatcher``'s machine code is cached, or None (in memory only)."""
    cache = getattr(dispatcher, '_cache', None)
    return getattr(cache, 'cache_path', None)


def compiled_marker(dispatcher):
    """A file in ``dispatcher``'s cache directory whose presence says that the kernels of the
    present sources (:func:`sources_stamp`) were compiled there; None without a disk cache."""
    directory = cache_directory(dispatcher)
    if directory is None:
        return None
    return Path(directory) / f'bicopter-compiled-{sources_stamp()[:16]}'


def state_field(index, cast=float, array='state'):
    """A property reading and writing ``self.<array>[index]`` (a kernel's state array) as
    ``cast``: how the Python face of a kernel shows the array's entries as attributes."""

    def get(self):
        return cast(getattr(self, array)[index])

    def set_(self, value):
        getattr(self, array)[index] = value

    return property(get, set_)
