"""The launcher compiles the nodes' kernels once, before a graph starts, and then only checks; its
monitor loads the one it calls before the plant is released."""

import subprocess
import sys
import textwrap

from bicopter_bringup import kernels
from bicopter_common import jit
from bicopter_sim.plant_kernel import step_command


def test_kernels_are_compiled_once_per_source_stamp(tmp_path, monkeypatch):
    marker = tmp_path / 'bicopter-compiled-0123'
    monkeypatch.setattr(jit, 'compiled_marker', lambda dispatcher: marker)
    calls = []
    monkeypatch.setattr(kernels, 'load_all', lambda: calls.append(1))
    lines = []
    assert kernels.ensure_compiled(lines.append) is True
    assert calls == [1] and marker.exists() and lines[0].startswith('compiling the kernels')
    assert kernels.ensure_compiled(lines.append) is False
    assert calls == [1] and len(lines) == 2


def test_the_marker_names_the_present_sources_and_lives_beside_the_cache():
    marker = jit.compiled_marker(step_command)
    assert marker.name == f'bicopter-compiled-{jit.sources_stamp()[:16]}'
    assert str(marker.parent) == jit.cache_directory(step_command)


def test_the_launch_monitor_loads_its_kernel_before_the_plant_is_released():
    # a process of its own: in this one an earlier test may have called the kernel already
    code = textwrap.dedent('''
        from bicopter_common.env import apply_ros_environment
        apply_ros_environment()
        from bicopter_common.rotations import quat_to_rpy
        from bicopter_common.testing import DomainLease
        from bicopter_bringup.launcher import _Monitor
        assert not quat_to_rpy.signatures
        lease = DomainLease()
        monitor = _Monitor(lease.domain_id, 'lockstep')
        print('loaded' if quat_to_rpy.signatures else 'not loaded')
        monitor.close()
        lease.release()
    ''')
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == 'loaded'
