"""The packages build with colcon as a ROS 2 workspace would, giving `ros2 run` executables.

colcon (from PyPI) builds the ament_python packages under src/ into a fresh install space; the
test checks what `ros2 run` and `ros2 launch` look up there: the executables under
lib/<package>/, the ament index markers, package.xml, config and launch files; and that sourcing
the install space puts `bicopter` on PATH (colcon-core writes a PATH hook for a prefix whose
bin/ holds a file, and bicopter_cli installs bin/bicopter).

Each package also runs with only what ``colcon build --packages-up-to <package>`` would build
(:func:`up_to`: the package and, recursively, its run and build dependencies among src/'s
packages, as colcon selects them): every module of the package imports and its first executable,
if it has one, starts, in an environment holding only those install prefixes (and the virtual
environment's third-party libraries, without its editable installs of our packages).
ament_python packages build without reading each other, so that install space is the one a
separate ``--packages-up-to`` build gives.
"""

import configparser
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from bicopter_common.env import ros_environment
from bicopter_testing.harness import DomainLease, GraphProbe, RosProcess

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'
COLCON = Path(sys.executable).parent / 'colcon'

# The first test also builds the workspace (~20 s of CPU; many minutes on a loaded machine).
pytestmark = pytest.mark.timeout(1800)


def declared_executables(package_dir):
    """console_scripts of a package's setup.py, in their order (none for a library)."""
    text = (package_dir / 'setup.py').read_text()
    if "'console_scripts'" not in text:
        return []
    scripts = text.split("'console_scripts'", 1)[1].split(']', 1)[0]
    return re.findall(r"'(\w+) = [\w.]+:\w+'", scripts)


def source_packages():
    return sorted(p.name for p in SRC.iterdir() if (p / 'package.xml').exists())


def up_to(package):
    """The packages ``colcon build --packages-up-to package`` builds: it and, recursively, its
    ``depend``/``exec_depend``/``build_depend``/``buildtool_depend`` among src/'s packages."""
    ours = set(source_packages())
    selected, todo = set(), [package]
    while todo:
        name = todo.pop()
        if name in selected:
            continue
        selected.add(name)
        root = ET.parse(SRC / name / 'package.xml').getroot()
        for tag in ('depend', 'exec_depend', 'build_depend', 'buildtool_depend'):
            todo += [e.text.strip() for e in root.findall(tag) if e.text.strip() in ours]
    return selected


#: Arguments for a node executable that needs some to start on its own (ports any free).
NODE_ARGS = {'ground_station': ['--ros-args', '-p', 'port:=0', '-p', 'foxglove_port:=0']}

#: Environment of an executable beyond the install space's: the virtual board compiles its
#: kernels before it starts, minutes on the install space's fresh cache, and this test asks
#: only that what it imports resolves.
NODE_ENV = {'virtual_board': {'NUMBA_DISABLE_JIT': '1'}}

#: Executables that are not a node by themselves: (arguments, expected exit status). The
#: container without its node list says so in one line (its nodes are other packages'); the
#: virtual board is a board behind MSP, not a node: on a port of its own for a few seconds.
TOOLS = {'bicopter': (['node', 'list'], 0), 'container': ([], 2),
         'virtual_board': (['--tcp', '0', '--duration', '3'], 0)}

#: Runs a script with the virtual environment's editable installs of our packages removed, so
#: only PYTHONPATH (the install space) can provide them.
WITHOUT_EDITABLES = (
    'import runpy, sys\n'
    'def ours(x):\n'
    '    return str(getattr(x, "__module__", "")).startswith("__editable__")\n'
    'sys.meta_path[:] = [f for f in sys.meta_path if not ours(f)]\n'
    'sys.path_hooks[:] = [h for h in sys.path_hooks if not ours(h)]\n'
    'sys.path_importer_cache.clear()\n'
    'sys.argv = sys.argv[1:]\n'
    'runpy.run_path(sys.argv[0], run_name="__main__")\n')

IMPORT_ALL = (
    'import importlib, pkgutil, sys\n'
    'package = importlib.import_module(sys.argv[1])\n'
    'for info in pkgutil.walk_packages(package.__path__, sys.argv[1] + "."):\n'
    '    importlib.import_module(info.name)\n'
    'print("imported", sys.argv[1])\n')


@pytest.fixture(scope='module')
def install_space(tmp_path_factory):
    if not COLCON.exists():
        pytest.skip('colcon is not installed in this environment')
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(SRC, ws / 'src', ignore=shutil.ignore_patterns('__pycache__', '*.egg-info'))
    result = subprocess.run([str(COLCON), 'build', '--event-handlers', 'console_direct-'],
                            cwd=ws, capture_output=True, text=True, timeout=1500)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return ws / 'install'


@pytest.mark.parametrize('package', sorted(p.name for p in SRC.iterdir()
                                           if (p / 'package.xml').exists()))
def test_package_installs_like_ament_python(install_space, package):
    prefix = install_space / package
    share = prefix / 'share' / package
    assert (share / 'package.xml').exists()
    assert (prefix / 'share/ament_index/resource_index/packages' / package).exists()
    src_dir = SRC / package
    for exe in declared_executables(src_dir):
        assert (prefix / 'lib' / package / exe).exists(), f'ros2 run {package} {exe} would fail'
    for cfg in (src_dir / 'config').rglob('*.yaml'):
        assert (share / cfg.relative_to(src_dir)).exists(), f'{cfg} is not installed'
    for launch in (src_dir / 'launch').glob('*.launch.py'):
        assert (share / 'launch' / launch.name).exists()


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    for package_dir in SRC.iterdir():
        if not (package_dir / 'package.xml').exists():
            continue
        cfg = configparser.ConfigParser()
        cfg.read(package_dir / 'setup.cfg')
        assert cfg['install']['install_scripts'] == f'$base/lib/{package_dir.name}'


def closure_environment(install, package, domain_id=None):
    """The environment of ``install`` restricted to what ``--packages-up-to package`` builds."""
    prefixes = [install / name for name in sorted(up_to(package))]
    env = ros_environment(domain_id=domain_id)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join([str(p) for p in prefixes] + [sys.prefix])
    py = f'python{sys.version_info.major}.{sys.version_info.minor}'
    env['PYTHONPATH'] = os.pathsep.join(str(p / 'lib' / py / 'site-packages') for p in prefixes)
    return env


@pytest.mark.parametrize('package', source_packages())
def test_package_runs_with_only_what_packages_up_to_builds(install_space, package, tmp_path):
    """With only its ``--packages-up-to`` install space, every module of the package imports
    and its first executable, if it has one, starts: a node joins the graph and stops with exit
    0 on SIGINT, a command-line tool does its job (exit 0), a node that needs arguments says so
    in one line (exit 2) — none stops at a missing module."""
    script = tmp_path / 'without_editables.py'
    script.write_text(IMPORT_ALL)
    env = closure_environment(install_space, package)
    result = subprocess.run([sys.executable, '-c', WITHOUT_EDITABLES, str(script), package],
                            env=env, capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, f'{package} with {sorted(up_to(package))}:\n' + (
        result.stdout[-2000:] + result.stderr[-3000:])

    executables = declared_executables(SRC / package)
    if not executables:
        return
    exe = executables[0]
    path = install_space / package / 'lib' / package / exe
    args, status = TOOLS.get(exe, (NODE_ARGS.get(exe, []), None))
    lease = DomainLease()
    probe = proc = None
    try:
        env = closure_environment(install_space, package, domain_id=lease.domain_id)
        proc = RosProcess([sys.executable, '-c', WITHOUT_EDITABLES, str(path), *args],
                          lease.domain_id, tmp_path / f'{exe}.log',
                          extra_env={**{k: env[k] for k in ('AMENT_PREFIX_PATH', 'PYTHONPATH')},
                                     **NODE_ENV.get(exe, {})})
        probe = GraphProbe(lease.domain_id, name='colcon_probe')
        if status is None:
            probe.wait_until(lambda: not proc.alive() or set(probe.node.get_node_names())
                             - {'colcon_probe'}, 120, f'{exe} to join the graph')
            assert proc.alive(), proc.output()[-3000:]
            probe.close()  # before its peer goes (bicopter_testing.harness.Graph.close)
            probe = None
            # a first start compiles the kernels (tens of seconds on a loaded machine): a node
            # interrupted meanwhile ends once the running callback has returned
            assert proc.stop(timeout=180.0) == 0, proc.output()[-3000:]
        else:
            probe.wait_until(lambda: not proc.alive(), 120, f'{exe} {" ".join(args)} to end')
            assert proc.proc.returncode == status, proc.output()[-3000:]
        out = proc.output()
        assert 'No module named' not in out and 'Traceback' not in out, out[-3000:]
        if status == 2:
            assert re.search(r'^error: ', out, re.M), out[-3000:]
    finally:
        if proc is not None:
            proc.stop()
        if probe is not None:
            probe.close()
        lease.release()


def test_bicopter_is_on_path_once_the_install_space_is_sourced(install_space):
    """``source install/setup.bash`` puts ``bicopter`` on PATH: the hooks of the packages
    ``--packages-up-to bicopter_cli`` builds, sourced in a shell whose PATH had none, find
    bicopter_cli's bin/bicopter, which runs (``bicopter node list``, exit 0)."""
    exe = install_space / 'bicopter_cli' / 'bin' / 'bicopter'
    assert exe.is_file() and os.access(exe, os.X_OK), 'bicopter_cli installs no bin/bicopter'
    source = ' && '.join(f'. "{install_space / name}/share/{name}/package.sh"'
                         for name in sorted(up_to('bicopter_cli')))
    lease = DomainLease()
    try:
        env = ros_environment(domain_id=lease.domain_id)
        env['PATH'] = os.pathsep.join(d for d in env.get('PATH', '').split(os.pathsep)
                                      if d and not (Path(d) / 'bicopter').exists())
        done = subprocess.run(['sh', '-c', f'{source} && command -v bicopter && '
                               'bicopter node list'],
                              env=env, capture_output=True, text=True, timeout=240)
    finally:
        lease.release()
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert done.stdout.splitlines()[0] == str(exe)
    assert 'Traceback' not in done.stderr, done.stderr[-3000:]
