"""Every package.xml declares what its package uses, and nothing else, with keys rosdep resolves.

The packages are found under src/ (a directory with a package.xml). A package *uses* what its
Python code imports and the ROS packages it names at run time: the packages whose nodes and
parameter files its config names (``package:`` and ``param_files`` in ``config/**/*.yaml``, the
launch profiles) and the ones its code starts or reads by name (a call whose first two arguments
are a package and an executable or file, ``node_command('bicopter_bridge', 'serial_bridge')``,
``config_file('bicopter_control', 'pid_testbed.yaml')``, or ``'-m', 'package.module'``). What
its installed code (``<pkg>/<pkg>/``, ``launch/``, ``config/``) uses must be a run dependency
(``exec_depend`` or ``depend``) and what its tests (``test/``) use a run or test dependency;
setup.py, ``tools/`` and ``benchmarks/`` are not installed and not scanned. The other way, every
run dependency must be used by the installed code and every test dependency by the tests (and
not be a run dependency already), except the few of :data:`DECLARED_FOR` that nothing imports,
each with its reason.

A use maps to a rosdep key: a ROS package is its own key (found in the ROS environment's ament
index, or one of :data:`ROS_PACKAGES_NOT_IN_THE_VENV`); a Python library maps by
:data:`PYTHON_KEYS`. A key must be one rosdistro defines (:data:`ROSDISTRO_KEYS`) or one the
project's own rosdep source ``rosdep.yaml`` defines (a pip key for a library rosdistro does not
know yet), and every pip package named there must be one this workspace locks (uv.lock).
"""

import ast
import os
from pathlib import Path
import re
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

#: The kinds of ROS interface in a type name ``package/<kind>/Type``.
INTERFACES = ('msg', 'srv', 'action')
#: An import line of a script held in a string.
SCRIPT_IMPORT = re.compile(r'^\s*(?:from|import)\s+(\w+)', re.M)

#: Run dependencies that no code imports or names, per package, and why they are declared.
DECLARED_FOR = {
    'bicopter_bringup': {'ros2launch': '`ros2 launch` itself, which runs launch/*.launch.py'},
    'bicopter_tools': {'python3-cmaes-pip': 'optuna imports it for the CMA-ES sampler of '
                                            '`bicopter autotune --sampler cmaes`'},
}

#: Packages a package's tests start by name without declaring them, and why.
UNDECLARED_TEST_USES = {
    'bicopter_common': {'bicopter_control': 'test_affinity.py starts a setpoint node; as a '
                        'test_depend it would close a cycle (control depends on common) that '
                        'colcon cannot order',
                        'bicopter_testing': 'the harness of its process tests; as a test_depend '
                        'it would close a cycle (bicopter_testing depends on common)'},
}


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


def _strings(node):
    return [a.value if isinstance(a, ast.Constant) and isinstance(a.value, str) else None
            for a in node]


def _texts(tree):
    """The string constants of a parsed file that are neither docstrings nor parts of f-strings
    (where a type name is an example in a message)."""
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            first = node.body[0] if node.body else None
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                skip.add(id(first.value))
        elif isinstance(node, ast.JoinedStr):
            skip |= {id(n) for n in ast.walk(node)}
    return [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str) and id(n) not in skip]


def named(paths, ros):
    """What the Python files under ``paths`` use without importing it: ROS packages named at run
    time — the first of two string arguments of a call (a package and an executable or file),
    ``'-m', 'package.module'``, a type name ``package/msg/Type`` (``srv``, ``action``) — and the
    imports of scripts held in strings (run by ``python -c``)."""
    found = set()
    for path in paths:
        for f in sorted(path.rglob('*.py')) if path.is_dir() else [path]:
            tree = ast.parse(f.read_text(), filename=str(f))
            for text in _texts(tree):
                parts = text.split('/')
                if len(parts) == 3 and parts[0] in ros and parts[1] in INTERFACES:
                    found.add(parts[0])
                found |= {name for name in SCRIPT_IMPORT.findall(text)
                          if name in ros or name in PYTHON_KEYS}
            for node in ast.walk(tree):
                if isinstance(node, ast.Call) and len(node.args) >= 2:
                    first, second = _strings(node.args[:2])
                    if first in ros and second is not None:
                        found.add(first)
                elif isinstance(node, (ast.List, ast.Tuple)):
                    items = _strings(node.elts)
                    found |= {b.split('.')[0] for a, b in zip(items, items[1:])
                              if a == '-m' and b and b.split('.')[0] in ros}
    return found


def configured(pkg, ros):
    """ROS packages named in the package's ``config/**/*.yaml``: ``package:`` values and the
    ``PKG/FILE`` entries of ``param_files`` (the launch profiles)."""
    found = set()

    def walk(value):
        if isinstance(value, dict):
            for key, item in value.items():
                if key == 'package' and isinstance(item, str):
                    found.add(item)
                elif key == 'param_files' and isinstance(item, list):
                    found.update(f.split('/')[0] for f in item if isinstance(f, str))
                else:
                    walk(item)
        elif isinstance(value, list):
            for item in value:
                walk(item)
    for f in sorted((pkg / 'config').rglob('*.yaml')):
        walk(yaml.safe_load(f.read_text()))
    return found & ros


def code_and_test_imports(pkg):
    """``(run imports, test imports)`` of package directory ``pkg``, its own name left out."""
    code = sorted((pkg / pkg.name).rglob('*.py')) + sorted((pkg / 'launch').glob('*.py'))
    tests = [pkg / 'test'] if (pkg / 'test').is_dir() else []
    return imports(code) - {pkg.name}, imports(tests) - {pkg.name}


def code_and_test_uses(pkg, ros):
    """``(run uses, test uses)`` of package directory ``pkg`` as rosdep keys (or None for a name
    without a key), its own name left out."""
    code, tests = code_and_test_imports(pkg)
    code_files = sorted((pkg / pkg.name).rglob('*.py')) + sorted((pkg / 'launch').glob('*.py'))
    code = code - OPTIONAL_IMPORTS | named(code_files, ros) | configured(pkg, ros)
    if (pkg / 'test').is_dir():
        tests |= named([pkg / 'test'], ros)
    return ({key_of(n, ros) for n in code - {pkg.name}},
            {key_of(n, ros) for n in tests - {pkg.name}})


def declared(pkg):
    """``(run keys, test keys)`` of a package.xml (``depend`` counts as both)."""
    run, test = declared_apart(pkg)
    return run, run | test


def declared_apart(pkg):
    """``(run keys, test-only keys)`` of a package.xml: ``depend`` and ``exec_depend``, and
    ``test_depend``."""
    root = ET.parse(pkg / 'package.xml').getroot()

    def keys(*tags):
        return {e.text.strip() for tag in tags for e in root.findall(tag)}
    return keys('depend', 'exec_depend'), keys('test_depend')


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
def test_package_xml_declares_everything_the_package_uses(pkg):
    ros = ros_packages_here()
    code, tests = code_and_test_imports(pkg)
    unknown = sorted(n for n in code | tests if key_of(n, ros) is None)
    assert not unknown, (f'{pkg.name} imports {unknown}: no rosdep key known; add the import '
                         f'to PYTHON_KEYS (and rosdep.yaml if rosdistro has no key)')
    run_uses, test_uses = code_and_test_uses(pkg, ros)
    run, test = declared(pkg)
    missing_run = sorted(run_uses - run)
    missing_test = sorted(test_uses - test - set(UNDECLARED_TEST_USES.get(pkg.name, {})))
    assert not missing_run, f'{pkg.name}/package.xml lacks <exec_depend> {missing_run}'
    assert not missing_test, f'{pkg.name}/package.xml lacks <test_depend> {missing_test}'


@pytest.mark.parametrize('pkg', packages(), ids=lambda p: p.name)
def test_package_xml_declares_nothing_the_package_does_not_use(pkg):
    run_uses, test_uses = code_and_test_uses(pkg, ros_packages_here())
    run, test_only = declared_apart(pkg)
    unused_run = sorted(run - run_uses - set(DECLARED_FOR.get(pkg.name, {})))
    unused_test = sorted(test_only - test_uses)
    assert not unused_run, (f'{pkg.name}/package.xml declares <exec_depend> {unused_run} that '
                            'its code neither imports nor names')
    assert not unused_test, (f'{pkg.name}/package.xml declares <test_depend> {unused_test} that '
                             'its tests neither import nor name')
    assert not run & test_only, (f'{pkg.name}/package.xml declares {sorted(run & test_only)} '
                                 'as run and test dependency')


def test_a_declared_but_unused_dependency_is_found(tmp_path):
    """The check the other way round catches a key nothing uses, and a package started by name
    (not imported) counts as used."""
    pkg = tmp_path / 'bicopter_demo'
    (pkg / 'bicopter_demo').mkdir(parents=True)
    (pkg / 'test').mkdir()
    (pkg / 'bicopter_demo' / 'core.py').write_text('import numpy\n')
    (pkg / 'test' / 'test_it.py').write_text(
        "def test_x(ros_graph):\n    ros_graph.start('bicopter_bridge', 'serial_bridge')\n")
    ros = {'bicopter_bridge', 'rclpy'}
    assert code_and_test_uses(pkg, ros) == ({'python3-numpy'}, {'bicopter_bridge'})


def test_every_python_key_is_one_rosdep_resolves():
    ours = project_rosdep_keys()
    unresolved = sorted(k for k in PYTHON_KEYS.values() if k not in ROSDISTRO_KEYS | set(ours))
    assert not unresolved, f'keys neither in rosdistro nor in rosdep.yaml: {unresolved}'
    assert not set(ours) & ROSDISTRO_KEYS, 'rosdep.yaml redefines a rosdistro key'


def test_every_project_rosdep_key_is_one_a_package_declares():
    """rosdep.yaml defines only keys some package.xml declares (or an optional import's)."""
    declared_keys = set().union(*(set().union(*declared(pkg)) for pkg in packages()))
    optional = {PYTHON_KEYS[name] for name in OPTIONAL_IMPORTS}
    unused = sorted(set(project_rosdep_keys()) - declared_keys - optional)
    assert not unused, f'rosdep.yaml defines keys no package.xml declares: {unused}'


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
