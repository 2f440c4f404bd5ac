"""Issues 15 and 26: the package layering of docs/architecture.md, core and shell, and the
module graph, checked on the code's own imports (the packages' code and tests, and tests/)."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location('import_graph', ROOT / 'scripts' / 'import_graph.py')
import_graph = importlib.util.module_from_spec(spec)
spec.loader.exec_module(import_graph)


def test_no_package_imports_what_it_must_not():
    assert import_graph.violations(import_graph.imports()) == []


def test_the_test_harness_is_imported_by_tests_only():
    table = {('bicopter_bringup', 'src/bicopter_bringup/bicopter_bringup/launcher.py'):
             [('bicopter_testing.harness', ['node_command'])],
             ('bicopter_control', 'src/bicopter_control/test/test_pid_node.py'):
             [('bicopter_testing.pytest_fixtures', ['ros_graph'])],
             ('tests', 'tests/test_startup.py'): [('bicopter_testing.harness', ['interrupt_at'])]}
    found = import_graph.violations(table)
    assert found == ['src/bicopter_bringup/bicopter_bringup/launcher.py: imports '
                     'bicopter_testing.harness; bicopter_testing is for tests only']
    assert not any('bicopter_testing' in dep for _, dep in import_graph.edges(table))


def test_the_rules_catch_a_forbidden_import():
    table = {('bicopter_control', 'x.py'): [('bicopter_sim.plant', ['Plant'])],
             ('bicopter_sim', 'y.py'): [('bicopter_cli.main', ['main'])],
             ('bicopter_bridge', 'z.py'): [('bicopter_control.pid_node', ['PidNode'])],
             ('bicopter_control', 'w.py'): [('bicopter_estimation.quaternion', ['rotate'])],
             ('bicopter_cli', 'v.py'): [('bicopter_ground_station.ground_station_node', [])],
             ('tests', 'tests/u.py'): [('bicopter_control.pid_node', ['PidNode']),
                                       ('bicopter_virtual_board.board_firmware', [])]}
    found = import_graph.violations(table)
    assert any('bicopter_control must not import bicopter_sim' in v for v in found)
    assert any('nothing imports bicopter_cli' in v for v in found)
    assert any('z.py: imports the node module bicopter_control.pid_node' in v for v in found)
    assert any('v.py: imports the node module' in v for v in found)  # the top too
    assert any('use bicopter_common.rotations' in v for v in found)
    assert not any(v.startswith('tests/') for v in found)  # the cross-package tests may


def test_the_bridge_imports_nothing_of_sim_estimation_or_control():
    table = import_graph.imports()
    assert ('bicopter_bridge', 'bicopter_common') in import_graph.edges(table)  # it is read
    found = {dep for pkg, dep in import_graph.edges(table) if pkg == 'bicopter_bridge'}
    assert found <= {'bicopter_common', 'bicopter_msp'}
    assert not found & {'bicopter_sim', 'bicopter_estimation', 'bicopter_control'}


def test_control_imports_nothing_of_estimation():
    pairs = import_graph.edges(import_graph.imports())
    assert ('bicopter_control', 'bicopter_common') in pairs
    assert ('bicopter_control', 'bicopter_estimation') not in pairs


def test_the_cross_package_tests_are_read_too():
    table = import_graph.imports()
    assert any(path == 'tests/test_closed_loop.py' and found for (pkg, path), found in
               table.items() if pkg == 'tests')


def test_cores_never_import_ros():
    assert import_graph.ros_violations(import_graph.modules()) == []


def test_the_core_rule_catches_ros_in_a_core_and_a_stale_shell():
    mods = {'bicopter_sim.plant': ('bicopter_sim', 'p.py', [('numpy', [])]),
            'bicopter_sim.wind': ('bicopter_sim', 'w.py', [('rclpy.node', ['Node'])]),
            'bicopter_sim.gusts': ('bicopter_sim', 'g.py', [('geometry_msgs.msg', ['Vector3'])]),
            'bicopter_sim.plant_node': ('bicopter_sim', 'n.py', [('rclpy', [])]),
            'bicopter_sim.executables': ('bicopter_sim', 'e.py', [('sensor_msgs.msg', [])]),
            'bicopter_sim.feed': ('bicopter_sim', 'f.py', [('math', [])])}
    found = import_graph.ros_violations(mods, shells={'bicopter_sim.feed', 'bicopter_sim.gone'})
    assert found == [
        'g.py: the core bicopter_sim.gusts imports ROS (geometry_msgs.msg); move that to its '
        'node, or list the module as a shell with the reason',
        'w.py: the core bicopter_sim.wind imports ROS (rclpy.node); move that to its node, or '
        'list the module as a shell with the reason',
        'f.py: listed as a ROS shell but imports no ROS',
        'bicopter_sim.gone: listed as a ROS shell but there is no such module']


def test_no_import_cycle_among_a_packages_modules():
    assert import_graph.cycles(import_graph.modules()) == []


def test_the_cycle_rule_sees_an_import_inside_a_function():
    mods = {'bicopter_msp.codec': ('bicopter_msp', 'c.py', [('bicopter_msp.parser',
                                                               ['StreamParser'])]),
            'bicopter_msp.parser': ('bicopter_msp', 'p.py', [('bicopter_msp.codec', ['Frame'])]),
            'bicopter_msp': ('bicopter_msp', 'i.py', [('bicopter_msp', ['codec'])])}
    assert import_graph.cycles(mods) == [
        'import cycle: bicopter_msp.codec <-> bicopter_msp.parser']


def test_every_package_has_a_rule_and_the_doc_shows_the_graph_of_the_code():
    assert set(import_graph.packages()) == set(import_graph.ALLOWED) | {import_graph.TOP}
    block = import_graph.doc_block(import_graph.DOC.read_text())
    assert block == import_graph.mermaid(import_graph.edges(import_graph.imports())), \
        'docs/architecture.md is out of date: run scripts/import_graph.py'


def test_the_readme_is_short_and_its_results_live_in_docs_results():
    """README.md is at most 150 lines (what it is, the two commands, the graph, using it,
    links); the measured figures are in docs/results.md, which it links."""
    readme = (ROOT / 'README.md').read_text().splitlines()
    assert len(readme) <= 150, f'README.md has {len(readme)} lines'
    assert any('docs/results.md' in line for line in readme)
    assert (ROOT / 'docs' / 'results.md').is_file()
