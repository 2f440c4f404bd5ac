"""Vehicle profiles: the paper's table verbatim, a physically consistent default, bad files."""

import math

import pytest

from bicopter_common.params import ConfigError
from bicopter_sim import vehicle
from bicopter_sim.vehicle import G, inertia_from_items, load_profile


def test_paper_profile_is_the_table_verbatim():
    p = load_profile('paper')
    assert (p.mass, p.gravity, p.rotor_height, p.arm_length, p.thrust_coefficient) == \
        (0.725, 9.81, 0.042, 0.225, 0.1222)
    assert p.inertia == (0.116e-3, 0.0408e-3, 0.105e-3)
    assert p.arm_length / p.inertia[0] == pytest.approx(1939.7, abs=0.05)


def test_default_profile_is_physically_consistent():
    p = load_profile('default')
    assert p.mass == pytest.approx(0.725, abs=1e-9)
    # X2216 800 KV + 10-inch prop on 3S: 0.8-0.9 kgf per rotor at full throttle
    assert 0.8 <= p.max_thrust / G <= 0.9
    # a 0.725 kg frame with 0.225 m arms: roll inertia at least the rotor groups' m·L²
    assert p.inertia[0] > 2 * 0.1 * p.arm_length ** 2
    ixx, iyy, izz = p.inertia
    assert ixx + iyy >= izz and iyy + izz >= ixx
    assert 1500 < p.hover_pwm() < 1800


def test_inertia_from_items_matches_point_masses_and_recentres():
    m, cog, inertia = inertia_from_items([
        {'mass': 1.0, 'pos': [0, 1, 2]}, {'mass': 1.0, 'pos': [0, -1, 2]}])
    assert m == 2 and cog == (0, 0, 2)
    assert inertia == pytest.approx((2.0, 0.0, 2.0))


def _write(tmp_path, monkeypatch, name, text):
    (tmp_path / f'vehicle_{name}.yaml').write_text(text)
    monkeypatch.setattr(vehicle, 'config_file', lambda pkg, fn: tmp_path / fn)


def test_bad_profiles_give_one_line_errors(tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match='no vehicle profile'):
        load_profile('does_not_exist')
    with pytest.raises(ConfigError, match='letters'):
        load_profile('../etc')
    real = vehicle.config_file('bicopter_sim', 'vehicle_default.yaml').read_text()
    _write(tmp_path, monkeypatch, 'default', real)
    (tmp_path / 'vehicle_neg.yaml').write_text('base: default\nmass: -1\n')
    with pytest.raises(ConfigError, match='mass must be a positive'):
        load_profile('neg')
    (tmp_path / 'vehicle_typo.yaml').write_text('base: default\nmas: 1\n')
    with pytest.raises(ConfigError, match='unknown field'):
        load_profile('typo')
    (tmp_path / 'vehicle_broken.yaml').write_text('base: default\nmass: [1, \n')
    with pytest.raises(ConfigError):
        load_profile('broken')
    (tmp_path / 'vehicle_cycle.yaml').write_text('base: cycle\n')
    with pytest.raises(ConfigError, match='cycle'):
        load_profile('cycle')
    (tmp_path / 'vehicle_tri.yaml').write_text('base: default\ninertia: [1.0, 0.1, 0.1]\n')
    with pytest.raises(ConfigError, match='triangle'):
        load_profile('tri')
    assert math.isfinite(load_profile('default').mass)


def test_a_profile_from_a_path_round_trips_what_write_profile_writes(tmp_path):
    from dataclasses import replace
    from bicopter_sim.vehicle import write_profile
    p = replace(load_profile('default'), inertia=(0.012, 0.0011, 0.0125), rotor_inertia=6e-05)
    path = write_profile(p, tmp_path / 'mine.yaml', header='identified\nfrom two bags',
                         comments={'inertia': 'identified'}, order=('inertia',))
    text = path.read_text()
    assert text.startswith('# identified\n# from two bags\ninertia: [')
    q = load_profile(str(path))
    assert q.name == 'mine' and replace(q, name=p.name) == p
    # a short file over a base: an installed name, or a path relative to the file
    (tmp_path / 'tweak.yaml').write_text('base: mine.yaml\nmass: 0.8\n')
    assert load_profile(str(tmp_path / 'tweak.yaml')).inertia == p.inertia
    (tmp_path / 'tweak2.yaml').write_text('base: default\nrig_viscous: [0.003, 0.003, 0.003]\n')
    assert load_profile(str(tmp_path / 'tweak2.yaml')).rig_viscous == (0.003,) * 3
    with pytest.raises(ConfigError, match='no vehicle profile file'):
        load_profile(str(tmp_path / 'missing.yaml'))
    with pytest.raises(ConfigError, match='ends? in .yaml'):
        write_profile(p, tmp_path / 'mine.txt')
