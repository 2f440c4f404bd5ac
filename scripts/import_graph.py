#!/usr/bin/env python3
"""The package import graph of ``src/``, drawn from the code, and the layering rules it must obey.

    .venv/bin/python scripts/import_graph.py          # check the rules, rewrite the picture
    .venv/bin/python scripts/import_graph.py --check  # check the rules and the doc only

Reads every Python file of every package under ``src/`` (its module directory and its ``test/``)
with :mod:`ast`, keeps the imports of our own packages, and writes the package graph as a Mermaid
block into ``docs/architecture.md`` (between the ``import-graph`` markers; GitHub and most
Markdown viewers draw it) and as ``docs/images/import_graph.png``. ``tests/test_architecture.py``
runs the same checks in the suite.
"""

import argparse
import ast
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / 'src'
DOC = ROOT / 'docs' / 'architecture.md'
PNG = ROOT / 'docs' / 'images' / 'import_graph.png'
BEGIN, END = '<!-- import-graph:begin -->', '<!-- import-graph:end -->'

# What each package may import besides itself (code and tests alike). bringup is the top: it
# may import everything and nothing imports it.
ALLOWED = {
    'bicopter_common': set(),
    'bicopter_sim': {'bicopter_common'},
    'bicopter_estimation': {'bicopter_common'},
    'bicopter_control': {'bicopter_common', 'bicopter_estimation'},
    'bicopter_bags': {'bicopter_common'},
    'bicopter_bridge': {'bicopter_common', 'bicopter_sim', 'bicopter_estimation',
                        'bicopter_control'},
    'bicopter_ground_station': {'bicopter_common', 'bicopter_bags'},
}
TOP = 'bicopter_bringup'
ROTATIONS = 'bicopter_common.rotations'


def packages():
    """Names of the packages under ``src/`` (directories with a package.xml)."""
    return sorted(p.name for p in SRC.iterdir() if (p / 'package.xml').is_file())


def _imported(tree):
    """``[(module, [names])]`` of every import statement in a parsed file (absolute imports)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.module, [a.name for a in node.names]))
    return out


def imports():
    """``{(package, file relative to ROOT): [(module, [names])]}`` for our own modules only."""
    ours = set(packages())
    table = {}
    for pkg in ours:
        for path in sorted((SRC / pkg).rglob('*.py')):
            if any(part in ('build', 'install') for part in path.relative_to(SRC).parts):
                continue
            found = [(mod, names) for mod, names in _imported(ast.parse(path.read_text()))
                     if mod.split('.')[0] in ours]
            table[(pkg, path.relative_to(ROOT).as_posix())] = found
    return table


def edges(table):
    """``{(importer, imported)}`` package pairs, self-imports left out."""
    return {(pkg, mod.split('.')[0]) for (pkg, _), found in table.items()
            for mod, _ in found if mod.split('.')[0] != pkg}


def violations(table):
    """One line per broken rule: a forbidden package edge, another package's node module, or
    rotation maths taken from anywhere but ``bicopter_common.rotations``."""
    out = []
    for (pkg, path), found in sorted(table.items()):
        for mod, names in found:
            dep = mod.split('.')[0]
            if dep == pkg:
                continue
            if dep == TOP:
                out.append(f'{path}: imports {mod}; nothing imports {TOP}')
            elif pkg != TOP and dep not in ALLOWED.get(pkg, set()):
                out.append(f'{path}: {pkg} must not import {dep} ({mod})')
            if pkg != TOP and mod.rsplit('.', 1)[-1].endswith('_node'):
                out.append(f'{path}: imports the node module {mod} of another package')
            if mod == 'bicopter_estimation.quaternion' and pkg != 'bicopter_estimation':
                out.append(f'{path}: takes rotation maths from {mod}; use {ROTATIONS}')
    return out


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
    pos = {n: ((i + 1) / (len(row) + 1), layer[n]) for row in rows.values()
           for i, n in enumerate(row)}
    fig, ax = plt.subplots(figsize=(9, 1.6 * (max(rows) + 1)))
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true',
                        help='only check the rules and that docs/architecture.md is current')
    args = parser.parse_args(argv)
    table = imports()
    bad = violations(table)
    for line in bad:
        print(line)
    block = mermaid(edges(table))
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
    draw(edges(table), PNG)
    print(f'wrote {DOC.relative_to(ROOT)} and {PNG.relative_to(ROOT)}')
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
