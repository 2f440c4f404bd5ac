"""Where evaluations run: this process, a local process pool (the default), or a Ray cluster.

An executor maps :func:`~bicopter_tools.tuning.evaluation.evaluate_chunk` over chunks of
(gain set, scenario) pairs and returns the results in the order of the pairs. Every pair is
evaluated deterministically, so the same pairs give the same numbers on any executor.
"""

import concurrent.futures as cf
import multiprocessing
import os
import signal
import time

from .evaluation import DEFAULT_BACKEND, evaluate_chunk

LOCAL_START_ATTEMPTS = 3


def _chunks(items, n):
    """``items`` in ``n`` nearly equal consecutive chunks (no empty ones)."""
    n = max(1, min(n, len(items)))
    size, extra = divmod(len(items), n)
    out, start = [], 0
    for i in range(n):
        end = start + size + (1 if i < extra else 0)
        out.append(items[start:end])
        start = end
    return out


class SerialExecutor:
    """Everything in this process (``--workers 1``)."""

    workers = 1
    description = 'this process'

    def __init__(self, backend=DEFAULT_BACKEND):
        self.backend = backend

    def evaluate(self, pairs, on_result=None):
        out = []
        for pair in pairs:
            out += evaluate_chunk(self.backend, [pair])
            if on_result:
                on_result(1)
        return out

    def close(self):
        pass


class PoolExecutor:
    """A local pool of ``workers`` processes (default: the CPUs this process may use)."""

    def __init__(self, workers=None, backend=DEFAULT_BACKEND, chunks_per_worker=4):
        self.workers = workers or len(os.sched_getaffinity(0))
        self.backend = backend
        self.chunks_per_worker = chunks_per_worker
        self.description = f'local pool of {self.workers} processes'
        # spawn: workers do not inherit the parent's threads (ROS, optuna's storage)
        self._pool = cf.ProcessPoolExecutor(self.workers,
                                            mp_context=multiprocessing.get_context('spawn'))

    def evaluate(self, pairs, on_result=None):
        pairs = list(pairs)
        chunks = _chunks(pairs, self.workers * self.chunks_per_worker)
        futures = [self._pool.submit(evaluate_chunk, self.backend, c) for c in chunks]
        if on_result:
            for f, c in zip(futures, chunks):
                f.add_done_callback(lambda _, n=len(c): on_result(n))
        out = []
        for f in futures:
            out += f.result()
        return out

    def close(self):
        self._pool.shutdown(cancel_futures=True)


class RayExecutor:
    """A Ray cluster: ``address`` 'local' starts a private one here with ``cpus`` CPUs; 'auto'
    joins the cluster this machine belongs to; 'HOST:PORT' or 'ray://HOST:10001' a remote one.
    Every node of the cluster needs this workspace installed (docs/tuning.md)."""

    def __init__(self, address, cpus=None, backend=DEFAULT_BACKEND, chunks_per_worker=4):
        if address == 'local':
            # Ray's processes otherwise listen on and talk to this machine's network address;
            # read when ray is first imported
            os.environ.setdefault('RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER', '0')
        try:
            import ray
        except ImportError:
            raise RuntimeError('--ray needs the optional dependency ray: '
                               '`.tools/bin/uv sync --group ray` (or pip install ray)') from None
        if address == 'local':
            # the variable above is read when ray is first imported; if something imported it
            # earlier in this process, the driver would still take this machine's network
            # address for its own
            from ray._private import ray_constants
            ray_constants.ENABLE_RAY_CLUSTER = False
        self._ray = ray
        kwargs = {'include_dashboard': False, 'log_to_driver': False,
                  'configure_logging': False}
        if address == 'local':
            kwargs['num_cpus'] = cpus or len(os.sched_getaffinity(0))
            kwargs['_node_ip_address'] = '127.0.0.1'
            # Ray runs its workers at nice 15, below everything else here: beside two busy
            # processes a 3-s sweep took 92 s instead of 6 s. A private instance's workers do
            # this command's work, as the pool's processes do, at its priority.
            kwargs['_system_config'] = {'worker_niceness': 0}
        else:
            kwargs['address'] = address
        # a private instance on a loaded machine may miss Ray's fixed 30 s for its raylet to
        # register; starting again usually succeeds
        attempts = LOCAL_START_ATTEMPTS if address == 'local' else 1
        for attempt in range(attempts):
            before = _children()
            try:
                ray.init(**kwargs)
                break
            except Exception as exc:  # Ray raises bare Exceptions (timeouts, refused connections)
                ray.shutdown()
                _stop(_children() - before)  # what the failed start left running
                if attempt + 1 == attempts:
                    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                    raise RuntimeError(f'could not start or reach Ray at {address!r}: {text}'
                                       ) from None
        self.workers = int(ray.cluster_resources().get('CPU', 1))
        self.backend = backend
        self.chunks_per_worker = chunks_per_worker
        self.description = f'Ray cluster at {address} with {self.workers} CPUs'
        self._remote = ray.remote(num_cpus=1)(evaluate_chunk)

    def evaluate(self, pairs, on_result=None):
        ray = self._ray
        pairs = list(pairs)
        chunks = _chunks(pairs, self.workers * self.chunks_per_worker)
        refs = [self._remote.remote(self.backend, c) for c in chunks]
        sizes = {ref: len(c) for ref, c in zip(refs, chunks)}
        results = {}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                results[ref] = ray.get(ref)
                if on_result:
                    on_result(sizes[ref])
        out = []
        for ref in refs:
            out += results[ref]
        return out

    def close(self):
        self._ray.shutdown()


def _children():
    """PIDs of this process's child processes (from /proc)."""
    me, out = os.getpid(), set()
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as f:
                    ppid = int(f.read().rsplit(')', 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == me:
                out.add(int(entry))
    return out


def _stop(pids, grace=5.0):
    """SIGTERM ``pids``, SIGKILL those still alive after ``grace`` seconds, reap them."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    deadline = time.monotonic() + grace
    left = set(pids)
    while left and time.monotonic() < deadline:
        for pid in list(left):
            try:
                if os.waitpid(pid, os.WNOHANG)[0]:
                    left.discard(pid)
            except ChildProcessError:
                left.discard(pid)
        time.sleep(0.1)
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass


def make_executor(workers=None, ray_address=None, ray_cpus=None, backend=DEFAULT_BACKEND):
    """The executor the command line asks for: Ray if ``ray_address``, else a pool of
    ``workers`` processes (this process alone for 1)."""
    if workers is not None and workers < 1:
        raise RuntimeError(f'--workers must be ≥ 1, got {workers}')
    if ray_address:
        return RayExecutor(ray_address, ray_cpus, backend)
    if workers == 1:
        return SerialExecutor(backend)
    return PoolExecutor(workers, backend)
