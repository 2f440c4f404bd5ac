"""The packages build with colcon as a ROS 2 workspace would, giving `ros2 run` executables.

colcon (from PyPI) builds the ament_python packages under src/ into a fresh install space; the
test checks what `ros2 run` and `ros2 launch` look up there: the executables under
lib/<package>/, the ament index markers, package.xml, config and launch files.
"""

import configparser
from pathlib import Path
import re
import shutil
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'
COLCON = Path(sys.executable).parent / 'colcon'


def declared_executables(package_dir):
    text = (package_dir / 'setup.py').read_text()
    return re.findall(r"'(\w+) = [\w.]+:\w+'", text)


@pytest.fixture(scope='module')
def install_space(tmp_path_factory):
    if not COLCON.exists():
        pytest.skip('colcon is not installed in this environment')
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(SRC, ws / 'src', ignore=shutil.ignore_patterns('__pycache__', '*.egg-info'))
    result = subprocess.run([str(COLCON), 'build', '--event-handlers', 'console_direct-'],
                            cwd=ws, capture_output=True, text=True, timeout=240)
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
