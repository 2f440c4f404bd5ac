"""Every package.xml declares what its package's Python code imports, with keys rosdep resolves.

The packages are found under src/ (a directory with a package.xml). For each, the imports of
its installed code (``<pkg>/<pkg>/`` and ``launch/``) must be run dependencies
(``exec_depend`` or ``depend``) and those of its tests (``test/``) run or test dependencies;
setup.py, ``tools/`` and ``benchmarks/`` are not installed and not scanned. An import maps to a
rosdep key: a ROS package is its own key (found in the ROS environment's ament index, or one of
:data:`ROS_PACKAGES_NOT_IN_THE_VENV`); a Python library maps by :data:`PYTHON_KEYS`. A key must
be one rosdistro defines (:data:`ROSDISTRO_KEYS`) or one the project's own rosdep source
``rosdep.yaml`` defines (a pip key for a library rosdistro does not know yet), and every pip
package named there must be one this workspace locks (uv.lock).
"""

import ast
import os
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'

#: Python import name → rosdep key. Keys of rosdistro's rosdep/python.yaml where it has one.
PYTHON_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'serial': 'python3-serial',
    'h5py': 'python3-h5py',
    'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis',
    'rosbags': 'python3-rosbags-pip',
    'foxglove': 'python3-foxglove-sdk-pip',
    'vqf': 'python3-vqf-pip',
    'lz4': 'python3-lz4',
    'backports': 'python3-backports-zstd-pip',
    'playwright': 'python3-playwright-pip',
    'numba': 'python3-numba-pip',
    'optuna': 'python3-optuna-pip',
    'tqdm': 'python3-tqdm-pip',
    'mcap': 'python3-mcap-pip',
    'mcap_ros2': 'python3-mcap-ros2-support-pip',
    'ray': 'python3-ray-pip',
}

#: Imports behind an option that names its extra (``bicopter autotune --ray``): their key must
#: resolve, but a package.xml does not make every user install them.
OPTIONAL_IMPORTS = {'ray'}

#: The keys of PYTHON_KEYS that rosdistro's rosdep/python.yaml defines (read there, 2025
#: revision): apt packages on Debian and Ubuntu.
ROSDISTRO_KEYS = {'python3-numpy', 'python3-scipy', 'python3-yaml', 'python3-matplotlib',
                  'python3-serial', 'python3-h5py', 'python3-pytest', 'python3-hypothesis'}

#: ROS packages the code imports that the PyPI virtual environment does not install.
ROS_PACKAGES_NOT_IN_THE_VENV = {'launch', 'launch_ros'}

#: Installed modules that only tests import (their imports count as test dependencies).
TEST_SUPPORT = {'pytest_fixtures.py', 'pytest_watchdog.py', 'pytest_node_logs.py'}


def packages():
    return sorted(p for p in SRC.iterdir() if (p / 'package.xml').exists())


def imports(paths):
    """Top-level names imported (absolutely) by the Python files under ``paths``."""
    found = set()
    for path in paths:
        for f in sorted(path.rglob('*.py')) if path.is_dir() else [path]:
            tree = ast.parse(f.read_text(), filename=str(f))
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    found |= {a.name.split('.')[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    found.add(node.module.split('.')[0])
    return {name for name in found if name not in sys.stdlib_module_names}


def code_and_test_imports(pkg):
    """``(run imports, test imports)`` of package directory ``pkg``, its own name left out."""
    code_dir = pkg / pkg.name
    support = [f for f in code_dir.rglob('*.py') if f.name in TEST_SUPPORT]
    code = [f for f in code_dir.rglob('*.py') if f.name not in TEST_SUPPORT]
    code += sorted((pkg / 'launch').glob('*.py'))
    tests = [pkg / 'test'] if (pkg / 'test').is_dir() else []
    return imports(code) - {pkg.name}, imports(tests + support) - {pkg.name}


def declared(pkg):
    """``(run keys, test keys)`` of a package.xml (``depend`` counts as both)."""
    root = ET.parse(pkg / 'package.xml').getroot()

    def keys(*tags):
        return {e.text.strip() for tag in tags for e in root.findall(tag)}
    run = keys('depend', 'exec_depend')
    return run, run | keys('test_depend')


def ros_packages_here():
    """Names of the ROS packages in this environment's ament index, and ours."""
    from bicopter_common.env import ros_environment
    found = {p.name for p in packages()}
    for prefix in ros_environment()['AMENT_PREFIX_PATH'].split(os.pathsep):
        index = Path(prefix) / 'share/ament_index/resource_index/packages'
        found |= {f.name for f in index.glob('*')}
    return found


def project_rosdep_keys():
    return yaml.safe_load((ROOT / 'rosdep.yaml').read_text())


def key_of(name, ros):
    if name in PYTHON_KEYS:
        return PYTHON_KEYS[name]
    if name in ros or name in ROS_PACKAGES_NOT_IN_THE_VENV:
        return name
    return None


@pytest.mark.parametrize('pkg', packages(), ids=lambda p: p.name)
def test_package_xml_declares_every_import(pkg):
    ros = ros_packages_here()
    code, tests = code_and_test_imports(pkg)
    run, test = declared(pkg)
    unknown = sorted(n for n in code | tests if key_of(n, ros) is None)
    assert not unknown, (f'{pkg.name} imports {unknown}: no rosdep key known; add the import '
                         f'to PYTHON_KEYS (and rosdep.yaml if rosdistro has no key)')
    missing_run = sorted({key_of(n, ros) for n in code - OPTIONAL_IMPORTS} - run)
    missing_test = sorted({key_of(n, ros) for n in tests} - test)
    assert not missing_run, f'{pkg.name}/package.xml lacks <exec_depend> {missing_run}'
    assert not missing_test, f'{pkg.name}/package.xml lacks <test_depend> {missing_test}'


def test_every_python_key_is_one_rosdep_resolves():
    ours = project_rosdep_keys()
    unresolved = sorted(k for k in PYTHON_KEYS.values() if k not in ROSDISTRO_KEYS | set(ours))
    assert not unresolved, f'keys neither in rosdistro nor in rosdep.yaml: {unresolved}'
    assert not set(ours) & ROSDISTRO_KEYS, 'rosdep.yaml redefines a rosdistro key'


def test_project_rosdep_pip_packages_are_the_locked_ones():
    """Each pip package rosdep.yaml names is a package uv.lock pins for this workspace."""
    import tomllib
    locked = {p['name'].lower().replace('_', '-')
              for p in tomllib.loads((ROOT / 'uv.lock').read_text())['package']}
    for key, rules in project_rosdep_keys().items():
        for platform, rule in rules.items():
            pip = rule.get('pip') if isinstance(rule, dict) else None
            for name in (pip or {}).get('packages', []):
                assert name.lower().replace('_', '-') in locked, (key, platform, name)


def test_no_test_dependency_makes_a_cycle():
    """colcon cannot order packages whose test dependencies form a cycle with their run
    dependencies (``Unable to order packages topologically``)."""
    names = {p.name for p in packages()}
    deps = {}
    for pkg in packages():
        run, test = declared(pkg)
        deps[pkg.name] = (run | test) & names
    for start in names:
        seen, stack = set(), list(deps[start])
        while stack:
            name = stack.pop()
            assert name != start, f'{start} depends on itself through {sorted(deps[start])}'
            if name not in seen:
                seen.add(name)
                stack += deps[name]
