"""``bicopter run PKG EXE [args…]``: ``ros2 run`` for a virtual environment."""

import re
import sys

from bicopter_common.run import executables, main as run_main

HELP = 'start a node like `ros2 run PKG EXE [--ros-args …]`'
ROS_PACKAGE_NAME = re.compile(r'[a-z][a-z0-9_]*')  # REP 144


def add_arguments(parser):
    parser.add_argument('package', nargs='?', help='package name, e.g. bicopter_sim')
    parser.add_argument('executable', nargs='?', help='executable, e.g. plant')
    parser.add_argument('args', nargs='*', help='arguments for the node (--ros-args …)')


def run(argv):
    """Run ``argv = [PKG, EXE, args…]``; with fewer, list what can be run."""
    if len(argv) < 2 or argv[0] in ('-h', '--help'):
        print('usage: bicopter run PACKAGE EXECUTABLE [--ros-args ...]\n\nexecutables:')
        for pkg, exe in executables(argv[0] if argv and not argv[0].startswith('-') else None):
            if ROS_PACKAGE_NAME.fullmatch(pkg):  # not the pip-installed ROS tools (ros-…)
                print(f'  {pkg} {exe}')
        return 0 if argv[:1] in (['-h'], ['--help']) else 2
    return run_main(argv)


def main(args):
    return run([a for a in (args.package, args.executable) if a] + list(args.args))


if __name__ == '__main__':
    sys.exit(run(sys.argv[1:]))
