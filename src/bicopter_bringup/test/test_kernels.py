"""The launcher compiles the nodes' kernels once, before a graph starts, and then only checks."""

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
