"""Compiled kernels: plain-Python functions that numba compiles when, and only when, it pays.

``@kernel`` marks a function (floats, tuples, float64 arrays; ``math`` only) as a kernel and
returns a :class:`Kernel`, a callable that runs the function either as the Python it is written
in or as numba's machine code for it. The source is the one implementation; the two give the same
numbers bit for bit (numba runs without fast-math), also when a process switches from one to the
other in the middle of a run (``tests/test_kernel_modes.py``).

How a process runs its kernels is its **mode**, set once before the first kernel call
(:func:`set_mode`; ``NUMBA_DISABLE_JIT=1`` forces ``interpreted``):

- ``eager`` (the default: tools, tuning, tests): the first call compiles the kernel, or loads it
  from the disk cache, and every call after runs the machine code;
- ``interpreted``: always the Python; numba is never imported (importing it alone costs
  ≈ 1.5 s of CPU): ``imu``, ``attitude_estimator``, ``pid`` and ``mixer``, whose Python takes
  5–45 µs of CPU per message;
- ``deferred``: the Python until :func:`load_in_background` has loaded the machine code in a
  thread of its own, then the machine code: the ``plant``, whose Python takes ≈ 0.5 ms per
  period (a fifth of a core at 357 Hz; 45 µs as machine code), so it answers from its first
  message and gets fast seconds later. A call whose argument types were not loaded then runs the
  Python instead of compiling in the caller's thread. While it loads, the loader holds the GIL
  most of the time: on a busy machine the node's callbacks waited up to hundreds of ms for it
  when the OS preempted the loader holding it, which is why a node whose Python is fast enough
  does not load at all.

The costs are ``benchmarks/bench_kernel_modes.py``'s.

The disk cache differs from numba's ``cache=True`` in two ways:

- **what makes it stale**: numba checks only the file that defines a function, so a kernel would
  keep stale machine code after an edit of a helper it calls from another file, or of a constant
  it reads (numba freezes globals into the code). Here each package that holds kernels declares
  the modules they live in and read (``KERNEL_MODULES`` in its ``__init__``) and the packages
  whose kernels they call (``KERNEL_DEPENDS``); a package's stamp hashes those files and its
  dependencies' stamps, so an edit recompiles that package and the ones above it, not the rest.
- **where it lives**: numba's own order — ``$NUMBA_CACHE_DIR`` if set, else ``__pycache__`` next
  to the source (an editable or colcon install), else the user's cache directory
  (``~/.cache/numba``, a read-only install) — and when none of them is writable the kernels are
  compiled in memory at every start (a warning says so) instead of failing.
"""

import functools
import hashlib
from importlib import import_module
from importlib.util import find_spec
import os
from pathlib import Path
import sys
import threading
import warnings

MODES = ('eager', 'interpreted', 'deferred')

#: numba options of every kernel: no fast-math, so results equal the interpreted code's bit for
#: bit (no reassociation, no fused multiply-add); no reference counting (numba's ``_nrt=False``):
#: a kernel never allocates an array (scratch arrays come from Python, which owns every array
#: for the whole call), so the atomic increments and decrements numba puts around each array
#: passed to a call are pure cost — in the plant's substep they were a fifth of the time. A
#: kernel that allocates fails to compile ("NRT required but not enabled").
OPTIONS = {'nogil': True, 'error_model': 'numpy', '_nrt': False}

LOADER_SWITCH_S = 0.001  # Python's GIL switch interval while it runs (default 0.005)

_mode = 'interpreted' if os.environ.get('NUMBA_DISABLE_JIT', '0') not in ('', '0') else 'eager'
_kernels = []  # every Kernel made in this process
_lock = threading.RLock()  # dispatcher creation (numba's typing may ask from any thread)
_loading = threading.local()  # .active: this thread is load_in_background's
_uncached = []


def set_mode(mode):
    """Choose how this process runs its kernels (one of :data:`MODES`); call before the first
    kernel call. ``NUMBA_DISABLE_JIT=1`` keeps ``interpreted`` whatever is asked."""
    global _mode
    if mode not in MODES:
        raise ValueError(f'kernel mode {mode!r}: one of {", ".join(MODES)}')
    if _mode != 'interpreted' or mode == 'interpreted' or not _jit_disabled():
        _mode = mode


def mode():
    """This process's kernel mode (:data:`MODES`)."""
    return _mode


def _jit_disabled():
    return os.environ.get('NUMBA_DISABLE_JIT', '0') not in ('', '0')


class Kernel:
    """A kernel: call it like the function it wraps (:attr:`py_func`).

    In numba-compiled code a Kernel is typed as its dispatcher, so kernels call kernels as
    machine code; from Python the call goes to the Python or the machine code by the mode.
    """

    def __init__(self, fn):
        self.py_func = fn
        self.dispatcher = None
        self._impl = self._first_call
        functools.update_wrapper(self, fn)

    def __call__(self, *args):
        return self._impl(*args)

    def __repr__(self):
        return f'<kernel {self.__module__}.{self.__qualname__}>'

    @property
    def signatures(self):
        """The argument types loaded as machine code so far (numba's), or ``[]``."""
        return [] if self.dispatcher is None else list(self.dispatcher.signatures)

    @property
    def uses_machine_code(self):
        """Whether a call from Python runs the machine code now (False before the first call)."""
        return self._impl == self._loaded or (self.dispatcher is not None
                                              and self._impl is self.dispatcher)

    def _first_call(self, *args):
        if _mode == 'eager':
            impl = self.compiled()
        else:
            impl = self.py_func if _mode == 'interpreted' else self._deferred
        with _lock:
            if self._impl == self._first_call:  # not switched by load_in_background meanwhile
                self._impl = impl
        return self._impl(*args)

    def _deferred(self, *args):
        if getattr(_loading, 'active', False):
            return self.compiled()(*args)
        return self.py_func(*args)

    def _loaded(self, *args):
        try:
            return self.dispatcher(*args)
        except TypeError:  # types never loaded (compiling is disabled), or a genuine error
            return self.py_func(*args)

    def compiled(self):
        """numba's dispatcher for this kernel (made on the first call; imports numba)."""
        if self.dispatcher is None:
            with _lock:
                if self.dispatcher is None:
                    self.dispatcher = _make_dispatcher(self.py_func)
        return self.dispatcher

    def _activate(self):
        """Deferred mode, after the load: the loaded machine code from now on, never a compile."""
        if self.dispatcher is not None and self.dispatcher.signatures:
            self.dispatcher.disable_compile()
            self._impl = self._loaded


def kernel(fn):
    """``fn`` as a :class:`Kernel` (nothing is compiled or imported until it runs)."""
    k = Kernel(fn)
    _kernels.append(k)
    return k


def load_in_background(warm, name='kernels', done=None):
    """Deferred mode: run ``warm()`` (calls that load every kernel a node needs, e.g. one step
    of a throwaway plant) as machine code in a daemon thread, then switch every loaded kernel
    to it; ``done(error_or_None)`` is called last in that thread. Returns the thread, or None
    outside deferred mode (eager loads on the first call, interpreted never)."""
    if _mode != 'deferred':
        return None

    def run():
        _loading.active = True
        # the node's callbacks wait at most 1 ms for the GIL instead of Python's 5. (Not a lower
        # OS priority for this thread: descheduled while it holds the GIL on a busy machine, it
        # would hold the callbacks up for as long: samples were lost that way.)
        interval = sys.getswitchinterval()
        sys.setswitchinterval(min(interval, LOADER_SWITCH_S))
        error = None
        try:
            warm()
        except Exception as exc:  # noqa: BLE001 - the node keeps its Python kernels
            error = exc
        finally:
            _loading.active = False
            sys.setswitchinterval(interval)
        if error is None:
            with _lock:
                for k in list(_kernels):
                    k._activate()
        if done is not None:
            done(error)

    thread = threading.Thread(target=run, name=name, daemon=True)
    thread.start()
    return thread


def _make_dispatcher(fn):
    numba = _numba()
    dispatcher = numba.njit(**OPTIONS)(fn)
    try:
        dispatcher._cache = _cache_class()(fn)
    except RuntimeError:  # no writable cache directory anywhere
        if not _uncached:
            warnings.warn('bicopter: no writable cache directory for the compiled kernels '
                          '(set NUMBA_CACHE_DIR): they are compiled at every start', stacklevel=3)
        _uncached.append(fn.__qualname__)
    return dispatcher


@functools.lru_cache(maxsize=None)
def _numba():
    """numba, imported once, with Kernel typed as its dispatcher inside compiled code."""
    import numba
    from numba.core import types
    from numba.extending import typeof_impl

    @typeof_impl.register(Kernel)
    def _typeof_kernel(val, _context):
        return types.Dispatcher(val.compiled())

    return numba


@functools.lru_cache(maxsize=None)
def package_stamp(package):
    """SHA-256 (hex) of ``package``'s kernel sources (``KERNEL_MODULES``, in order) and of the
    stamps of its ``KERNEL_DEPENDS``: what makes a compiled kernel of ``package`` stale."""
    pkg = import_module(package)
    h = hashlib.sha256()
    for dep in getattr(pkg, 'KERNEL_DEPENDS', ()):
        h.update(f'{dep}\0{package_stamp(dep)}\0'.encode())
    for module in getattr(pkg, 'KERNEL_MODULES', ()):
        spec = find_spec(f'{package}.{module}')
        h.update(f'{package}.{module}\0'.encode())
        if spec is not None and spec.origin and os.path.exists(spec.origin):
            with open(spec.origin, 'rb') as f:
                h.update(f.read())
    return h.hexdigest()


def package_of(k):
    """The top-level package a kernel (or function) is defined in."""
    return getattr(k, 'py_func', k).__module__.partition('.')[0]


@functools.lru_cache(maxsize=None)
def _cache_class():
    from numba.core import caching

    class StampMixin:
        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._stamp = package_stamp(package_of(py_func))

        def get_source_stamp(self):
            return self._stamp

    class UserProvided(StampMixin, caching.UserProvidedCacheLocator):
        pass

    class InTree(StampMixin, caching.InTreeCacheLocator):
        pass

    class UserWide(StampMixin, caching.UserWideCacheLocator):
        pass

    class Impl(caching.CompileResultCacheImpl):
        _locator_classes = [UserProvided, InTree, UserWide]

    class Cache(caching.FunctionCache):
        _impl_class = Impl

    return Cache


def cache_directory(k):
    """Where kernel ``k``'s machine code is cached, or None (in memory only)."""
    cache = getattr(k.compiled(), '_cache', None)
    return getattr(cache, 'cache_path', None)


def compiled_marker(packages):
    """A file whose presence says that every kernel of ``packages`` was compiled into this
    install's cache for their present sources (:func:`package_stamp`). It lives in the user's
    cache directory (``$XDG_CACHE_HOME/bicopter``, else ``~/.cache/bicopter``) and its name
    hashes the stamps, where the packages are installed and ``$NUMBA_CACHE_DIR``, so checking it
    needs neither numba nor the kernels."""
    h = hashlib.sha256(os.environ.get('NUMBA_CACHE_DIR', '').encode())
    for p in sorted(packages):
        h.update(f'\0{p}:{package_stamp(p)}:{find_spec(p).origin}'.encode())
    base = Path(os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache') / 'bicopter'
    return base / f'kernels-compiled-{h.hexdigest()[:16]}'


def state_field(index, cast=float, array='state'):
    """A property reading and writing ``self.<array>[index]`` (a kernel's state array) as
    ``cast``: how the Python face of a kernel shows the array's entries as attributes."""

    def get(self):
        return cast(getattr(self, array)[index])

    def set_(self, value):
        getattr(self, array)[index] = value

    return property(get, set_)
