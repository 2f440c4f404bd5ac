#!/usr/bin/env python3
"""The package import graph of ``src/``, drawn from the code, and the rules it must obey.

    .venv/bin/python scripts/import_graph.py          # check the rules, rewrite the picture
    .venv/bin/python scripts/import_graph.py --check  # check the rules and the doc only

Reads every Python file of every package under ``src/`` (its module directory, ``launch/`` and
``test/``) and of the cross-package tests in ``tests/`` with :mod:`ast`, keeps the imports of
our own packages and of ROS, and checks:

- layering: a package imports only the packages :data:`ALLOWED` names for it (code and tests
  alike); nothing imports :data:`TOP`; ``tests/`` may import every package; :data:`TEST_ONLY`
  is imported by no package's code or launch files, only by tests and development tools;
- no package imports another package's node module (``*_node``): nodes are composed by name
  through the ``bicopter_nodes`` entry points, and what another package needs of a node lives
  in a core module (``tests/`` may read a node's specs);
- rotation maths only from ``bicopter_common.rotations``;
- cores never import ROS: a module of a package's code that is not a ROS shell (:func:`is_shell`:
  a ``*_node`` module, an ``executables`` module, or one of :data:`SHELLS`) imports neither
  rclpy nor any ROS interface or launch package; every listed shell imports ROS;
- no import cycle among the modules of a package (imports inside functions count).

It writes the package graph as a Mermaid block into ``docs/architecture.md`` (between the
``import-graph`` markers; GitHub and most Markdown viewers draw it) and as
``docs/images/import_graph.png``. ``tests/test_architecture.py`` runs the same checks in the
suite.
"""

import argparse
import ast
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'
TESTS = 'tests'
DOC = ROOT / 'docs' / 'architecture.md'
PNG = ROOT / 'docs' / 'images' / 'import_graph.png'
BEGIN, END = '<!-- import-graph:begin -->', '<!-- import-graph:end -->'

_CORE = {'bicopter_common', 'bicopter_sim', 'bicopter_estimation', 'bicopter_control'}
# What each package may import besides itself (code and tests alike).
ALLOWED = {
    'bicopter_common': set(),
    'bicopter_msp': {'bicopter_common'},
    'bicopter_sim': {'bicopter_common'},
    'bicopter_estimation': {'bicopter_common'},
    'bicopter_control': {'bicopter_common'},
    'bicopter_bags': {'bicopter_common'},
    'bicopter_bridge': {'bicopter_common', 'bicopter_msp'},
    # the firmware's loop on the simulator, answering MSP; its tests drive the bridge against it
    'bicopter_virtual_board': _CORE | {'bicopter_msp', 'bicopter_bridge'},
    'bicopter_ground_station': {'bicopter_common', 'bicopter_bags'},
    'bicopter_bringup': set(_CORE),
    'bicopter_tools': _CORE | {'bicopter_bags', 'bicopter_bringup'},
    'bicopter_testing': {'bicopter_common'},
}
# Test-only: the harness and the pytest plugins, which tests and development tools (a package's
# test/, benchmarks/, tools/, and tests/) may import and no package's code (nor launch/) does;
# not an edge of the package graph.
TEST_ONLY = 'bicopter_testing'
# The top: the bicopter command may import every package, and nothing imports it.
TOP = 'bicopter_cli'
ROTATIONS = 'bicopter_common.rotations'

#: ROS shells that are neither a ``*_node`` nor an ``executables`` module, and why.
SHELLS = {
    # bicopter_common's node plumbing: entry and executor, parameters, QoS, /diagnostics, the
    # in-process bus, stamps, the sole-publisher check, message types by name; the test harness
    'bicopter_common.diagnostics': 'publishes /diagnostics',
    'bicopter_common.executors': "rclpy's executors",
    'bicopter_common.local_bus': 'in-process topics of composed nodes',
    'bicopter_common.msgtypes': 'message classes by type name',
    'bicopter_common.node_main': 'the node entry point',
    'bicopter_common.params': 'parameter descriptors',
    'bicopter_common.qos': 'QoS profiles',
    'bicopter_common.sole_publisher': "a topic's publishers from the graph",
    'bicopter_common.stamps': 'builtin_interfaces stamps',
    'bicopter_common.stop_signals': 'rclpy shutdown on signals',
    'bicopter_testing.harness': 'the process-test harness',
    'bicopter_testing.pytest_lanes': "guards rclpy's Context.init in the fast lane",
    'bicopter_estimation.node_feed': 'feeds recorded IMU samples to estimator processes',
    'bicopter_bringup.launcher': 'watches the graph it starts',
    'bicopter_bringup.ros2_launch': 'builds ros2 launch descriptions',
    'bicopter_cli.node_verb': 'the CLI node',
    'bicopter_cli.param_verb': 'parameter services',
    'bicopter_cli.topic_verb': 'topic subscriptions',
    'bicopter_cli.apply_gains': 'parameter services',
    'bicopter_cli.record_verb': "rclpy's topic-name rules",
}

#: Top-level names that are ROS itself (besides interface packages, :func:`is_ros`).
ROS_NAMES = {'rclpy', 'launch', 'launch_ros', 'rosidl_runtime_py', 'rosbag2_py'}


def is_ros(name):
    """Whether importing top-level ``name`` is importing ROS: rclpy, launch, rosidl, or an
    interface package (``*_msgs``, ``*_srvs``, ``*_interfaces``)."""
    return name in ROS_NAMES or name.endswith(('_msgs', '_srvs', '_interfaces'))


def is_shell(module):
    """Whether ``module`` (dotted) is a ROS shell: a node, an executable, or one of
    :data:`SHELLS`."""
    last = module.rsplit('.', 1)[-1]
    return last.endswith('_node') or last == 'executables' or module in SHELLS


def packages():
    """Names of the packages under ``src/`` (directories with a package.xml)."""
    return sorted(p.name for p in SRC.iterdir() if (p / 'package.xml').is_file())


def _imported(tree, module=None, is_package=False):
    """``[(module, [names])]`` of every import statement in a parsed file; relative imports are
    resolved against ``module`` (the file's dotted name) when it is given, else left out."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.ImportFrom) and module is not None:
            parts = module.split('.')
            base = parts[:len(parts) - node.level + (1 if is_package else 0)]
            out.append(('.'.join(base + ([node.module] if node.module else [])),
                        [a.name for a in node.names]))
    return out


def _files():
    """``[(package, path)]`` of every Python file the rules cover (build and install trees of a
    colcon workspace left out)."""
    out = []
    for pkg in packages():
        for path in sorted((SRC / pkg).rglob('*.py')):
            if not any(part in ('build', 'install') for part in path.relative_to(SRC).parts):
                out.append((pkg, path))
    out += [(TESTS, path) for path in sorted((ROOT / TESTS).rglob('*.py'))]
    return out


def module_name(pkg, path):
    """The dotted module name of ``path`` when it is part of package ``pkg``'s code (under
    ``src/<pkg>/<pkg>/``), else None."""
    code = SRC / pkg / pkg
    if code not in path.parents:
        return None
    parts = path.relative_to(code.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imports():
    """``{(package, file relative to ROOT): [(module, [names])]}``: the imports of our own
    packages, for the package graph."""
    ours = set(packages())
    table = {}
    for pkg, path in _files():
        found = [(mod, names) for mod, names in _imported(ast.parse(path.read_text()))
                 if mod.split('.')[0] in ours]
        table[(pkg, path.relative_to(ROOT).as_posix())] = found
    return table


def modules():
    """``{module: (package, file relative to ROOT, [(module, [names])])}`` of every module of the
    packages' code, relative imports resolved: for the core/shell and cycle rules."""
    out = {}
    for pkg, path in _files():
        name = module_name(pkg, path) if pkg != TESTS else None
        if name is not None:
            tree = ast.parse(path.read_text())
            out[name] = (pkg, path.relative_to(ROOT).as_posix(),
                         _imported(tree, name, path.name == '__init__.py'))
    return out


def edges(table):
    """``{(importer, imported)}`` package pairs, self-imports, ``tests/`` and the test-only
    package's users left out."""
    return {(pkg, mod.split('.')[0]) for (pkg, _), found in table.items()
            for mod, _ in found
            if mod.split('.')[0] not in (pkg, TEST_ONLY) and pkg != TESTS}


def violations(table):
    """One line per broken rule of the package graph: a forbidden package edge, another
    package's node module, or rotation maths taken from anywhere but
    ``bicopter_common.rotations``."""
    out = []
    for (pkg, path), found in sorted(table.items()):
        for mod, names in found:
            dep = mod.split('.')[0]
            if dep == pkg:
                continue
            if dep == TOP:
                out.append(f'{path}: imports {mod}; nothing imports {TOP}')
            elif dep == TEST_ONLY:
                if pkg != TESTS and path.startswith((f'src/{pkg}/{pkg}/', f'src/{pkg}/launch/')):
                    out.append(f'{path}: imports {mod}; {TEST_ONLY} is for tests only')
            elif pkg not in (TOP, TESTS) and dep not in ALLOWED.get(pkg, set()):
                out.append(f'{path}: {pkg} must not import {dep} ({mod})')
            if pkg != TESTS and mod.rsplit('.', 1)[-1].endswith('_node'):
                out.append(f'{path}: imports the node module {mod} of another package')
            if mod == 'bicopter_estimation.quaternion' and pkg != 'bicopter_estimation':
                out.append(f'{path}: takes rotation maths from {mod}; use {ROTATIONS}')
    return out


def ros_violations(mods, shells=SHELLS):
    """One line per core module that imports ROS, and per listed shell that is not one (missing,
    or importing no ROS): ``mods`` as :func:`modules` gives them."""
    out = []
    for name, (_, path, found) in sorted(mods.items()):
        ros = sorted({mod for mod, _ in found if is_ros(mod.split('.')[0])})
        if ros and not is_shell(name):
            out.append(f'{path}: the core {name} imports ROS ({", ".join(ros)}); move that to '
                       'its node, or list the module as a shell with the reason')
    for name in sorted(shells):
        if name not in mods:
            out.append(f'{name}: listed as a ROS shell but there is no such module')
        elif not any(is_ros(mod.split('.')[0]) for mod, _ in mods[name][2]):
            out.append(f'{mods[name][1]}: listed as a ROS shell but imports no ROS')
    return out


def cycles(mods):
    """One line per import cycle among the modules of a package (Tarjan's strongly connected
    components of the module graph; an import inside a function counts)."""
    graph = {}
    for name, (_, _, found) in mods.items():
        targets = set()
        for mod, names in found:
            targets |= {t for t in [mod, *(f'{mod}.{n}' for n in names)] if t in mods}
        graph[name] = sorted(targets - {name})
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(f'import cycle: {" <-> ".join(sorted(component))}')

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def mermaid(pairs):
    """A Mermaid ``graph`` of the package edges, packages in a fixed order."""
    lines = ['```mermaid', 'graph BT']
    for a, b in sorted(pairs):
        lines.append(f'    {a.removeprefix("bicopter_")} --> {b.removeprefix("bicopter_")}')
    lines.append('```')
    return '\n'.join(lines)


def _layers(pairs, names):
    """Layer index per package: 0 for those importing nothing, else one above what they import
    (a cycle, itself a broken rule, is drawn anyway)."""
    deps = {n: {b for a, b in pairs if a == n} for n in names}
    layer = {}
    while len(layer) < len(names):
        ready = [n for n in names if n not in layer and deps[n] <= set(layer)]
        # In a cycle nothing is ready: place the package with the fewest unplaced imports.
        n = ready[0] if ready else min((n for n in names if n not in layer),
                                       key=lambda n: len(deps[n] - set(layer)))
        layer[n] = 1 + max((layer[d] for d in deps[n] if d in layer), default=-1)
    return layer


def draw(pairs, path):
    """The graph as a PNG, packages in layers (bottom: imports nothing), arrows importer →
    imported."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    names = packages()
    layer = _layers(pairs, names)
    rows = {}
    for n in sorted(names, key=lambda n: (layer[n], n)):
        rows.setdefault(layer[n], []).append(n)

    def place():
        return {n: ((i + 1) / (len(row) + 1), layer[n]) for row in rows.values()
                for i, n in enumerate(row)}
    pos = place()
    # fewer crossings: a few sweeps ordering each layer by the mean place of its neighbours
    for _ in range(4):
        for k in sorted(rows):
            def mean_x(n):
                xs = [pos[b][0] for a, b in pairs if a == n] + [pos[a][0] for a, b in pairs
                                                                 if b == n]
                return sum(xs) / len(xs) if xs else pos[n][0]
            rows[k].sort(key=lambda n: (mean_x(n), n))
            pos = place()
    fig, ax = plt.subplots(figsize=(10, 1.4 * (max(rows) + 1)))
    for a, b in sorted(pairs):
        ax.annotate('', xy=pos[b], xytext=pos[a],
                    arrowprops=dict(arrowstyle='->', color='0.45', shrinkA=16, shrinkB=16))
    for n, (x, y) in pos.items():
        ax.text(x, y, n.removeprefix('bicopter_'), ha='center', va='center', fontsize=11,
                bbox=dict(boxstyle='round,pad=0.4', fc='#e8f0fe', ec='#3367d6'))
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.5, max(rows) + 0.5)
    ax.axis('off')
    ax.set_title('bicopter packages: an arrow points from importer to imported', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def doc_block(text):
    """The text between the markers of ``docs/architecture.md`` (None when they are missing)."""
    if BEGIN not in text or END not in text:
        return None
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip()


def all_violations():
    """Every broken rule of the tree, one line each."""
    mods = modules()
    return violations(imports()) + ros_violations(mods) + cycles(mods)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true',
                        help='only check the rules and that docs/architecture.md is current')
    args = parser.parse_args(argv)
    bad = all_violations()
    for line in bad:
        print(line)
    block = mermaid(edges(imports()))
    text = DOC.read_text()
    if doc_block(text) is None:
        print(f'{DOC.relative_to(ROOT)}: missing the {BEGIN} … {END} markers')
        return 1
    if args.check:
        if doc_block(text) != block:
            print(f'{DOC.relative_to(ROOT)} is out of date: run scripts/import_graph.py')
            return 1
        return 1 if bad else 0
    head, rest = text.split(BEGIN, 1)
    DOC.write_text(f'{head}{BEGIN}\n{block}\n{END}{rest.split(END, 1)[1]}')
    draw(edges(imports()), PNG)
    print(f'wrote {DOC.relative_to(ROOT)} and {PNG.relative_to(ROOT)}')
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
