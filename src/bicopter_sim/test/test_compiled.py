"""The compiled kernels: the same numbers as their source run as plain Python, one stream of
random numbers however it is consumed, a batch equal to its single vehicles, the cache stamp."""

import ast
from dataclasses import replace
from importlib import import_module
import json
import os
from pathlib import Path
import subprocess
import sys
import warnings

import numpy as np
import pytest

from bicopter_common import jit
from bicopter_sim.fleet import Fleet
from bicopter_sim.noise import NormalStream
from bicopter_sim.simulated_bicopter import SimulatedBicopter
from bicopter_sim.vehicle import load_profile

CASES = [dict(wind_knots=9.0, seed=3), dict(mode='flight', seed=4, wind_knots=5.0),
         dict(profile='paper', wind_knots=10.0, wind_start=0.1, seed=5)]

RUN = '''
import json, math, sys
from bicopter_sim.simulated_bicopter import SimulatedBicopter
out = []
for kw in json.loads(sys.argv[1]):
    sim = SimulatedBicopter(**kw)
    hp = sim.hover_pwm()
    for k in range(60):
        s = sim.step((hp + 40 * math.sin(k / 7), hp - 30, 1500 + 200 * math.sin(k / 5),
                      float('nan') if k == 30 else 1460))
    out.append([list(s.acc), list(s.gyro), list(s.quaternion), list(s.position),
                list(s.state.gust), sim.input_counts.as_dict()])
print(json.dumps(out))
'''


def _run(env_extra):
    env = dict(os.environ, **env_extra)
    done = subprocess.run([sys.executable, '-c', RUN, json.dumps(CASES)], env=env,
                          capture_output=True, text=True, timeout=600, check=True)
    return json.loads(done.stdout)


def test_compiled_kernels_give_the_interpreted_numbers_bit_for_bit():
    # NUMBA_DISABLE_JIT runs the very same kernel source as plain Python: no fast-math, no
    # reordering may change a single bit (JSON round-trips floats exactly)
    assert _run({}) == _run({'NUMBA_DISABLE_JIT': '1'})


def test_a_stream_is_the_same_sequence_whatever_the_take_sizes():
    a = NormalStream(np.random.default_rng(9), 3000)
    b = NormalStream(np.random.default_rng(9), 30)
    got_a = [v for _ in range(500) for v in a.take(12)]
    got_b = []
    while len(got_b) < len(got_a):
        got_b += b.take(3) + b.take(6)
    assert got_a == got_b[:len(got_a)]
    assert got_a == np.random.default_rng(9).standard_normal(6000).tolist()


def test_each_vehicle_of_a_fleet_is_its_simulated_bicopter():
    p = load_profile('default')
    kws = [dict(seed=1, wind_knots=8.0), dict(seed=2, wind_knots=10.0, wind_start=0.05),
           dict(seed=3), dict(seed=4, mode='flight')]
    kws.append(dict(profile=replace(p, mass=0.8, servo_deadband_us=8.0), seed=5, wind_knots=9))
    ref = [SimulatedBicopter(**{'profile': p, **kw}) for kw in kws]
    fleet = Fleet([SimulatedBicopter(**{'profile': p, **kw}) for kw in kws])
    hp = p.hover_pwm()
    cmd = np.array([[hp, hp, 1510.0, 1490.0]] * len(ref))
    cmd[1, 0] = np.nan  # a bad value: held and counted in that vehicle alone
    for k in range(50):
        fs = fleet.step(cmd + 20 * np.sin(k / 9))
        for v, sim in enumerate(ref):
            s = sim.step(tuple(cmd[v] + 20 * np.sin(k / 9)))
            assert (tuple(fs.acc[v]), tuple(fs.gyro[v]), tuple(fs.quaternion[v])) == (
                s.acc, s.gyro, s.quaternion)
    readings, attitude = fleet.run(cmd, 80)
    for v, sim in enumerate(ref):
        samples = sim.run(tuple(cmd[v]), 80)
        assert np.array_equal(readings[v, :, 3:], [s.gyro for s in samples])
        assert np.array_equal(attitude[v], [s.quaternion for s in samples])
        assert tuple(fleet.counts[v]) == (sim.input_counts.nonfinite, sim.input_counts.clamped)
    assert fleet.counts[1, 0] == 130 and fleet.counts[0, 0] == 0


def test_every_module_with_kernels_is_part_of_its_package_stamp():
    src = Path(__file__).resolve().parents[2]
    missing = []
    for f in src.glob('bicopter_*/bicopter_*/**/*.py'):
        text = f.read_text()
        if ('@kernel' in text or '= kernel(' in text) and f.name != 'jit.py':
            package = f.relative_to(src).parts[1]
            module = '.'.join(f.relative_to(src / package / package).with_suffix('').parts)
            if module not in import_module(package).KERNEL_MODULES:
                missing.append(f'{package}.{module}')
    assert not missing, f'add them to their package\'s KERNEL_MODULES: {missing}'


def test_kernels_call_only_the_kernels_of_the_packages_they_depend_on():
    src = Path(__file__).resolve().parents[2]
    wrong = []
    for init in src.glob('bicopter_*/bicopter_*/__init__.py'):
        package = init.parent.name
        pkg = import_module(package)
        allowed = {package, *getattr(pkg, 'KERNEL_DEPENDS', ())}
        for module in getattr(pkg, 'KERNEL_MODULES', ()):
            tree = ast.parse((init.parent / (module.replace('.', '/') + '.py')).read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and node.module:
                    top = node.module.partition('.')[0]
                    if top.startswith('bicopter_') and top not in allowed:
                        wrong.append(f'{package}.{module} imports {node.module}')
    assert not wrong, wrong


def test_a_package_stamp_changes_with_its_sources_and_its_dependencies_only(tmp_path,
                                                                            monkeypatch):
    before = {p: jit.package_stamp(p) for p in ('bicopter_common', 'bicopter_sim',
                                                'bicopter_control')}
    copy = tmp_path / 'rotations.py'
    copy.write_text(Path(jit.__file__).with_name('rotations.py').read_text() + '\n# edit\n')
    real = jit.find_spec

    def fake(name):
        if name == 'bicopter_common.rotations':
            return type('Spec', (), {'origin': str(copy)})()
        return real(name)

    monkeypatch.setattr(jit, 'find_spec', fake)
    jit.package_stamp.cache_clear()
    try:
        after = {p: jit.package_stamp(p) for p in before}
        assert all(after[p] != before[p] for p in before)  # all three depend on common
        copy_sim = tmp_path / 'wind.py'
        copy_sim.write_text('# edit\n')
        monkeypatch.setattr(jit, 'find_spec', lambda name: (
            type('Spec', (), {'origin': str(copy_sim)})() if name == 'bicopter_sim.wind'
            else real(name)))
        jit.package_stamp.cache_clear()
        assert jit.package_stamp('bicopter_sim') != before['bicopter_sim']
        assert jit.package_stamp('bicopter_control') == before['bicopter_control']
    finally:
        jit.package_stamp.cache_clear()


def _square(x):
    return x * x


def test_cache_falls_back_to_the_user_directory_then_to_memory(monkeypatch, tmp_path):
    if jit.mode() == 'interpreted':
        pytest.skip('NUMBA_DISABLE_JIT is set')
    numba = jit._numba()
    locators = {c.__name__: c for c in jit._cache_class()._impl_class._locator_classes}

    def read_only(self):
        raise OSError('read-only file system')

    monkeypatch.setattr(numba.config, 'CACHE_DIR', '')
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path / 'cache'))
    monkeypatch.setattr(locators['InTree'], 'ensure_cache_path', read_only)
    k = jit.kernel(_square)
    assert str(tmp_path / 'cache') in jit.cache_directory(k)  # a read-only install
    assert k(3.0) == 9.0
    monkeypatch.setattr(locators['UserWide'], 'ensure_cache_path', read_only)
    monkeypatch.setattr(jit, '_uncached', [])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        k = jit.kernel(_square)
        assert jit.cache_directory(k) is None
    assert 'compiled at every start' in str(caught[0].message)
    assert k(4.0) == 16.0
