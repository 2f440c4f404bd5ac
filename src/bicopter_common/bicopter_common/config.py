"""Where a package's installed files are: colcon install space, a wheel in a venv, or the source.

``ament_index_python`` answers in a ROS install or a non-editable venv install; an editable
install (the development venv) has no share directory, so the source tree's ``config/`` is used.
"""

from pathlib import Path

import yaml


def share_dir(package):
    """The package's share directory (holding ``config/``, ``launch/``, ``package.xml``)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory(package))
        if (path / 'package.xml').exists():
            return path
    except Exception:  # not indexed (editable install) or AMENT_PREFIX_PATH unset
        pass
    module = __import__(package)
    source = Path(module.__file__).resolve().parent.parent
    if (source / 'package.xml').exists():
        return source
    raise FileNotFoundError(f'cannot find the share directory of {package}')


def config_file(package, name):
    """Path of ``config/<name>`` in ``package``."""
    return share_dir(package) / 'config' / name


def load_yaml(path):
    """Read a YAML file into Python objects."""
    with open(path, encoding='utf-8') as f:
        return yaml.safe_load(f) or {}


def node_parameters(path, node_name):
    """The ``ros__parameters`` of ``node_name`` (or ``/**``) in a ROS parameter file, merged."""
    data = load_yaml(path)
    out = {}
    for key in ('/**', '**', node_name, '/' + node_name.lstrip('/')):
        section = data.get(key)
        if isinstance(section, dict):
            out.update(section.get('ros__parameters', {}))
    return out
