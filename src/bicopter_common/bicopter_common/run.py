"""``ros2 run`` without the ros2 CLI: start a package's executable by its console-script entry.

``python -m bicopter_common.run PKG EXE [args…]`` finds the ``console_scripts`` entry point named
EXE in the distribution named PKG (what colcon's ament_python installs as ``lib/PKG/EXE``) and runs
it with ``argv = [EXE, args…]``, so ``--ros-args -r __node:=… -p … --params-file …`` reach rclpy
exactly as under ``ros2 run``.
"""

from importlib import metadata
import sys


def node_command(package, executable, *args):
    """The argv that starts ``executable`` of ``package`` as ``ros2 run`` would."""
    return [sys.executable, '-m', 'bicopter_common.run', package, executable, *args]


def find_executable(package, executable):
    """The entry point of ``executable`` in ``package``; raise LookupError with what exists."""
    try:
        dist = metadata.distribution(package)
    except metadata.PackageNotFoundError:
        raise LookupError(f"Package '{package}' not found") from None
    scripts = {ep.name: ep for ep in dist.entry_points if ep.group == 'console_scripts'}
    if executable not in scripts:
        have = ', '.join(sorted(scripts)) or 'none'
        raise LookupError(f"No executable '{executable}' in package '{package}' (has: {have})")
    return scripts[executable]


def executables(package=None):
    """``[(package, executable)]`` of every installed ament_python package (or just one)."""
    out = []
    for dist in metadata.distributions():
        name = dist.metadata['Name']
        if package is not None and name != package:
            continue
        for ep in dist.entry_points:
            if ep.group == 'console_scripts' and _is_ros_package(dist):
                out.append((name, ep.name))
    return sorted(set(out))


def _is_ros_package(dist):
    files = dist.files or []
    if any('resource_index/packages' in str(f) for f in files):
        return True
    top = (dist.read_text('top_level.txt') or '').split()
    for module in top:
        try:
            from .config import share_dir
            share_dir(module)
            return True
        except Exception:
            continue
    return False


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) < 2:
        print('usage: python -m bicopter_common.run PACKAGE EXECUTABLE [args ...]',
              file=sys.stderr)
        return 2
    try:
        entry = find_executable(argv[0], argv[1])
    except LookupError as exc:
        print(exc, file=sys.stderr)
        return 1
    sys.argv = [argv[1], *argv[2:]]
    result = entry.load()()
    return result if isinstance(result, int) else 0


if __name__ == '__main__':
    sys.exit(main())
