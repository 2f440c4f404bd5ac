"""Issue 15: the package layering of docs/architecture.md, checked on the code's own imports."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location('import_graph', ROOT / 'scripts' / 'import_graph.py')
import_graph = importlib.util.module_from_spec(spec)
spec.loader.exec_module(import_graph)


def test_no_package_imports_what_it_must_not():
    assert import_graph.violations(import_graph.imports()) == []


def test_the_rules_catch_a_forbidden_import():
    table = {('bicopter_control', 'x.py'): [('bicopter_sim.plant', ['Plant'])],
             ('bicopter_sim', 'y.py'): [('bicopter_bringup.cli', ['main'])],
             ('bicopter_bridge', 'z.py'): [('bicopter_control.pid_node', ['PidNode'])],
             ('bicopter_control', 'w.py'): [('bicopter_estimation.quaternion', ['rotate'])]}
    found = import_graph.violations(table)
    assert any('bicopter_control must not import bicopter_sim' in v for v in found)
    assert any('nothing imports bicopter_bringup' in v for v in found)
    assert any('node module bicopter_control.pid_node' in v for v in found)
    assert any('use bicopter_common.rotations' in v for v in found)


def test_every_package_has_a_rule_and_the_doc_shows_the_graph_of_the_code():
    assert set(import_graph.packages()) == set(import_graph.ALLOWED) | {import_graph.TOP}
    block = import_graph.doc_block(import_graph.DOC.read_text())
    assert block == import_graph.mermaid(import_graph.edges(import_graph.imports())), \
        'docs/architecture.md is out of date: run scripts/import_graph.py'
