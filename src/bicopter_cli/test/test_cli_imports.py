"""What a ``bicopter`` call imports: only the verb it names, and no numeric stack for help.

Start-up time is mostly imports (numpy, scipy, numba, matplotlib and rclpy are each tenths of a
second to seconds on a busy machine), so listing the verbs must import none of the verb modules
and a graph verb's help must not pull in the numeric stack.
"""

import subprocess
import sys

import pytest

HEAVY = ('numpy', 'numba', 'scipy', 'matplotlib')

PROBE = '''
import sys
from bicopter_cli.main import main
try:
    main({argv!r})
except SystemExit:
    pass
print()
print(' '.join(sorted(m for m in sys.modules)))
'''


def imported(*argv):
    """The modules loaded by ``bicopter ARGV…`` run in a fresh interpreter."""
    out = subprocess.run([sys.executable, '-c', PROBE.format(argv=list(argv))],
                         capture_output=True, text=True, timeout=300, check=True).stdout
    return set(out.strip().splitlines()[-1].split())


@pytest.mark.parametrize('argv', [('--help',), ('node', 'list', '--help'),
                                  ('topic', 'list', '--help'), ('param', 'get', '--help')])
def test_help_does_not_import_the_numeric_stack(argv):
    modules = imported(*argv)
    assert not {m.split('.')[0] for m in modules} & set(HEAVY), sorted(
        m for m in modules if m.split('.')[0] in HEAVY)[:10]


def test_help_imports_only_the_named_verb():
    verbs = {m for m in imported('--help') if m.endswith('_verb')}
    assert verbs == set(), verbs
    verbs = {m for m in imported('node', 'list', '--help') if m.endswith('_verb')}
    assert verbs == {'bicopter_cli.node_verb'}, verbs
    assert 'rclpy' not in imported('node', '--help')
