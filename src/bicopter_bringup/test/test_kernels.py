"""The launcher compiles the nodes' kernels once, before a graph starts, and then only checks a
marker, which needs neither numba nor the kernels; the launch monitor runs without numba."""

import subprocess
import sys
import textwrap

from bicopter_bringup import kernels


def test_kernels_are_compiled_once_per_source_stamp(tmp_path, monkeypatch):
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))
    calls, lines = [], []
    assert kernels.ensure_compiled(lines.append, compile_=lambda: calls.append(1)) is True
    assert calls == [1] and kernels.marker().exists() and lines[0].startswith('compiling the')
    assert str(kernels.marker()).startswith(str(tmp_path / 'bicopter'))
    assert kernels.ensure_compiled(lines.append, compile_=lambda: calls.append(1)) is False
    assert calls == [1] and len(lines) == 2


def _fresh(code):
    run = subprocess.run([sys.executable, '-c', textwrap.dedent(code)], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    return run.stdout.strip()


def test_checking_the_marker_imports_no_numba():
    assert _fresh('''
        import sys
        from bicopter_bringup import kernels
        kernels.marker().exists()
        print('numba' in sys.modules)
    ''') == 'False'


def test_the_launch_monitor_converts_attitudes_without_numba():
    assert _fresh('''
        import sys
        from bicopter_common.env import apply_ros_environment
        apply_ros_environment()
        from bicopter_common.cdr import OdometryData
        from bicopter_testing.harness import DomainLease
        from bicopter_bringup.launcher import _Monitor
        lease = DomainLease()
        monitor = _Monitor(lease.domain_id, 'lockstep')
        z3, z36 = (0.0,) * 3, (0.0,) * 36
        monitor._on_state(OdometryData(10**9, 'world', 'base_link', z3, (0.0, 0.0, 0.0, 1.0),
                                       z36, z3, z3, z36))
        print(monitor.truth, 'numba' in sys.modules)
        monitor.close()
        lease.release()
    ''') == '[(1.0, 0.0, 0.0)] False'
