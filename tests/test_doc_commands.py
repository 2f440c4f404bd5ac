"""Every shell command README.md and docs/*.md show works as shown (issue 27).

The commands are the lines of the fenced ``sh``/``bash``/``shell`` blocks (``\\`` continuations
joined, ``#`` comments dropped, ``;`` and ``&&`` lists split, ``a|b|c`` alternatives expanded)
and the ``$ `` lines of ``console`` blocks and of untagged ones. Each runs in a fresh temporary
directory with the venv's ``bicopter`` console script first on PATH, its own ``ROS_DOMAIN_ID``
and discovery on loopback. A bag the command names (``analyze``, ``bag``, ``replay``) is a small
synthetic run written there first.

Most commands run as shown. The few that need hardware, a running graph, or minutes, or that run
until Ctrl-C, are in :data:`HOW`, each with the way it runs instead and why. A command that no
longer parses, names an executable that does not exist, or exits non-zero fails its test, whose
id is the doc file and line.
"""

from dataclasses import dataclass
import json
import math
import os
from pathlib import Path
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from bicopter_testing.harness import DomainLease

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
SHELL_TAGS = {'sh', 'bash', 'shell'}
BIN = Path(sys.executable).parent
RUN_TIMEOUT_S = 300.0      # a generous bound for one command on a busy 2-core machine
CONCURRENT = 4            # commands at a time (each mostly waits for a CPU when busy)
REFUSAL_BOUND_S = 10.0     # a command that printed its first line and is still running has started
STARTED_BOUND_S = 120.0    # a command that runs until Ctrl-C: stopped after its first line or this

# How the commands that cannot run as shown run instead: (regex on the command, how, why).
# Hows: 'parse' = the argv is parsed by bicopter's own parser (and a `run` verb's PKG EXE must
# exist), nothing runs; 'help' = `<verb …> --help` (the doc shows a synopsis with placeholders);
# 'until-stopped' = started, Ctrl-C after its first line of output (or a bound): it must not
# have failed by then; 'duration N' = run with `--duration N`; 'held' = run on a bag whose lock
# the test holds, exit status 1 and the doc's refusal expected; 'skip' = not run.
HOW = [
    (r'^scripts/(demo|test)\b', 'skip',
     'sets up the venv and runs the demo or the whole suite: minutes, and it is what runs this'),
    (r'^ros2 ', 'skip', 'needs a ROS 2 install and a colcon workspace'),
    (r'^(git clone|cd bicopter$|scripts/setup$|\.venv/bin/ray )', 'skip',
     'sets up a Ray cluster across machines'),
    (r'port:=/dev/ttyUSB', 'skip', 'needs the flight board on a serial port'),
    (r'(^|\s)(&|kill)\b|&$', 'skip',
     'a job-control workflow: tested end to end in '
     'src/bicopter_bringup/test/test_analysis_reestimation.py'),
    (r'…|\[|<[a-z_]+>.*<|[A-Z]{2,}_?[A-Z]*( |$)', 'help', 'a synopsis with placeholders'),
    (r'^bicopter (node|topic|param) ', 'parse',
     'needs a running graph; the introspection verbs have their own graph tests'),
    (r'^bicopter run bicopter_virtual_board virtual_board --pty', 'parse',
     'a pty board that serves until Ctrl-C for a bridge started by hand'),
    (r'^bicopter (run \S+ (plant|imu|attitude_estimator|ground_station|serial_bridge)|gui)\b',
     'parse', 'a node that runs until Ctrl-C on fixed ports or devices others may hold'),
    (r'^bicopter run bicopter_common container', 'parse', 'a container of nodes until Ctrl-C'),
    (r'^bicopter (record|bag record|run bicopter_bags recorder)\b', 'until-stopped',
     'records until Ctrl-C'),
    (r'^bicopter replay .* -l\b', 'until-stopped', 'loops over the bag until Ctrl-C'),
    (r'^bicopter (bag repair|replay) runs/x$', 'held',
     'shows the refusal of a bag that a recorder is writing'),
    (r'^bicopter bag info runs/x$', 'held',
     'shows the "Being written" line of a bag that a recorder is writing'),
    (r'^bicopter launch testbed .*--record', 'duration 5',
     'a whole graph: 5 s of it show that it runs, records and prints the RMSE'),
    (r'^bicopter launch ', 'parse', 'a whole graph for 20–60 s; one testbed launch runs above'),
    (r'^bicopter experiment ', 'parse', 'four graph runs of 28 s of sim time'),
    (r'^bicopter (autotune|sweep)\b', 'parse', 'hundreds of closed-loop runs'),
    (r'^bicopter identify ', 'parse', 'needs a recorded excitation run'),
    (r'^\S*python \S*benchmarks/', 'help', 'a benchmark: seconds to minutes of load'),
]

BAG_VERBS = re.compile(r'^bicopter (?:analyze|bag info|bag repair|replay) (\S+)|bag:=(\S+)')


@dataclass(frozen=True)
class DocCommand:
    """One command a doc shows: ``text`` as written (one of a ``;``/``&&`` list)."""

    doc: str
    line: int
    text: str

    @property
    def id(self):
        return f'{self.doc}:{self.line}:{self.text.split(" #")[0][:48]}'


def _logical_lines(lines, start):
    """``(line number, text)`` of a block's commands: a line that ends in ``\\``, or leaves a
    quote open, goes on in the next; an indented line goes on from the one before."""
    out = []
    block_indent = min((len(t) - len(t.lstrip()) for t in lines if t.strip()), default=0)
    for n, raw in enumerate(lines, start):
        text = raw.rstrip()[block_indent:]
        if out and (out[-1][1].endswith('\\') or _open_quote(out[-1][1])
                    or (text[:1].isspace() and text.strip())):
            first, before = out.pop()
            out.append((first, before.removesuffix('\\').rstrip() + ' ' + text.strip()))
        else:
            out.append((n, text))
    return out


def _open_quote(text):
    try:
        shlex.split(text, comments=True)
    except ValueError:
        return True
    return False


def _strip_comment(text):
    """``text`` without a trailing ``# …`` comment (a ``#`` outside quotes after a blank)."""
    quote = None
    for i, c in enumerate(text):
        if quote:
            quote = None if c == quote else quote
        elif c in '"\'':
            quote = c
        elif c == '#' and (i == 0 or text[i - 1].isspace()):
            return text[:i].rstrip()
    return text.strip()


def _expand(text):
    """The commands of one shell line: ``;``/``&&`` lists split, ``a|b`` alternatives expanded."""
    commands = []
    for part in re.split(r'\s*(?:;|&&)\s+', text):
        m = re.search(r'\b([\w-]+(?:\|[\w-]+)+)\b', part)
        if m:
            commands += [part[:m.start()] + alt + part[m.end():] for alt in m.group(1).split('|')]
        elif part:
            commands.append(part)
    return commands


def extract(path):
    """Every :class:`DocCommand` of the markdown file ``path``."""
    rel = path.relative_to(ROOT).as_posix()
    lines = path.read_text().splitlines()
    found, tag, block, block_start = [], None, [], 0
    for n, line in enumerate(lines, 1):
        fence = re.match(r'\s*(```+|~~~+)\s*([\w-]*)', line)
        if fence and tag is None:
            tag, block, block_start = fence.group(2) or 'text', [], n + 1
            continue
        if fence:
            for start, text in _logical_lines(block, block_start):
                body = text.strip()
                if body.startswith('$ '):
                    body = body[2:]
                elif tag not in SHELL_TAGS:
                    continue
                body = _strip_comment(body)
                found += [DocCommand(rel, start, c) for c in _expand(body)]
            tag = None
            continue
        if tag is not None:
            block.append(line)
    return found


COMMANDS = [c for doc in DOCS for c in extract(doc)]


def _table_how(command):
    text = re.sub(r'^\.venv/bin/bicopter ', 'bicopter ', command.text)
    for pattern, mode, why in HOW:
        if re.search(pattern, text):
            return mode, why
    return 'run', ''


def _verb(command):
    """What a command exercises: ``bicopter tune``, ``bicopter bag info``, ``bicopter run PKG
    EXE``, or a script's path."""
    words = command.text.split()
    return ' '.join(words[:4 if words[1:2] == ['run'] else 3 if words[1:2] == ['bag'] else 2])


def _hows():
    """``{command: (how, why)}``: :data:`HOW`'s, and a command whose verb (:func:`_verb`) an
    earlier one runs the same way is parsed only (its verb's start-up is what costs time on a
    busy machine, and the first one showed it); a synopsis whose ``--help`` an earlier one
    showed is not run again."""
    out, first = {}, {}
    for c in COMMANDS:
        mode, why = _table_how(c)
        key = (_verb(c), mode)
        if mode not in ('skip', 'parse', 'held') and key in first:
            again = 'skip' if mode == 'help' else 'parse'
            mode, why = again, f'{_verb(c)} runs ({mode}) at {first[key]}'
        first.setdefault(key, f'{c.doc}:{c.line}')
        out[c] = (mode, why)
    return out


def how(command):
    """``(how, why)`` of ``command``; ``('run', '')`` when it runs as shown."""
    return HOWS[command]


HOWS = _hows()


def _argv(command, workdir):
    """The argv of ``command``: ``bicopter`` from the venv, repo paths made absolute."""
    argv = shlex.split(command.text.replace('<bag>', 'bag'))
    if argv[0] == '.venv/bin/python':
        argv[0] = sys.executable
    elif argv[0] == '.venv/bin/bicopter':
        argv[0] = 'bicopter'
    for i, arg in enumerate(argv):
        head = arg.split('/')[0]
        if '/' in arg and head in ('src', 'benchmarks', 'scripts') and (ROOT / arg).exists():
            argv[i] = str(ROOT / arg)
    return argv


def _env(domain_id):
    env = dict(os.environ)
    env.update(PATH=f'{BIN}{os.pathsep}{env.get("PATH", "")}', ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.pop('ROS_STATIC_PEERS', None)
    return env


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory):
    """8 s of a level vehicle at rest: attitude, truth, setpoint and raw IMU at 100 Hz."""
    from geometry_msgs.msg import Vector3Stamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from bicopter_bags.writer import BagWriter
    from bicopter_common.msgtypes import message_definition
    from bicopter_common.stamps import from_sec

    path = tmp_path_factory.mktemp('docbag') / 'run'
    w = BagWriter(path, fsync=False)
    topics = {name: w.add_topic(name, type_name, *message_definition(type_name)) for name, type_name
              in (('/attitude', 'geometry_msgs/msg/Vector3Stamped'),
                  ('/sim/state', 'nav_msgs/msg/Odometry'),
                  ('/setpoint/attitude', 'geometry_msgs/msg/Vector3Stamped'),
                  ('/imu/data_raw', 'sensor_msgs/msg/Imu'))}
    for k in range(800):
        t = 10.0 + k / 100.0
        ns = int(round(t * 1e9))
        for name, msg in (('/attitude', Vector3Stamped()), ('/sim/state', Odometry()),
                          ('/setpoint/attitude', Vector3Stamped()), ('/imu/data_raw', Imu())):
            msg.header.stamp = from_sec(t)
            if name == '/sim/state':
                msg.pose.pose.orientation.w = 1.0
            elif name == '/attitude':
                msg.vector.x = math.radians(0.5 * math.sin(t))
            elif name == '/imu/data_raw':
                msg.linear_acceleration.z = 9.81
            w.write(topics[name], ns, serialize_message(msg))
    w.close()
    return path


@pytest.fixture(scope='module')
def parsed(tmp_path_factory):
    """``{argv as JSON: error or ''}`` of every 'parse' command, from one parser process."""
    argvs = [_argv(c, ROOT)[1:] for c in COMMANDS if how(c)[0] == 'parse']
    script = tmp_path_factory.mktemp('parse') / 'parse.py'
    script.write_text('''
import contextlib, io, json, sys
from bicopter_cli.main import build_parser
from bicopter_common.run import executables
parser, known, out = build_parser(), set(executables()), {}
for argv in json.load(sys.stdin):
    err = io.StringIO()
    if argv[0] == 'run':  # main() hands everything after PKG EXE to the node, as ros2 run
        bad = tuple(argv[1:3]) not in known
        out[json.dumps(argv)] = ('no executable ' + ' '.join(argv[1:3])) if bad else ''
        continue
    try:
        with contextlib.redirect_stderr(err):
            parser.parse_args(argv)
        out[json.dumps(argv)] = ''
    except SystemExit:
        out[json.dumps(argv)] = err.getvalue().strip().splitlines()[-1]
print(json.dumps(out))
''')
    done = subprocess.run([sys.executable, str(script)], input=json.dumps(argvs), text=True,
                          capture_output=True, timeout=RUN_TIMEOUT_S, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def _place_bags(command, workdir, run_bag):
    """Copy the synthetic run to the bag path ``command`` names; that path, or None."""
    m = BAG_VERBS.search(command.text.replace('<bag>', 'bag'))
    if m is None:
        return None
    target = workdir / (m.group(1) or m.group(2))
    if not target.exists():
        shutil.copytree(run_bag, target)
    return target


def _until_stopped(argv, cwd, env):
    """Start ``argv``; Ctrl-C once it printed a line (or after a bound): its output and exit
    status (0 or 130 after a Ctrl-C it took; a refusal's own status whether or not it had ended
    when the Ctrl-C came)."""
    log = cwd / 'out.log'
    with open(log, 'wb') as f:
        proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=f, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + STARTED_BOUND_S
    while proc.poll() is None and time.monotonic() < deadline and not log.read_text().strip():
        time.sleep(0.1)
    try:  # a refusal ends right after its line: its own status, not the Ctrl-C's
        proc.wait(REFUSAL_BOUND_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(RUN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return log.read_text(errors='replace'), proc.returncode


def _run(argv, cwd, env):
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=RUN_TIMEOUT_S, stdin=subprocess.DEVNULL)
    return done.returncode, done.stdout + done.stderr


def execute(command, workdir, run_bag):
    """Run ``command`` in ``workdir`` as :data:`HOW` says; '' when it worked, else why not."""
    mode, _ = how(command)
    argv = _argv(command, workdir)
    if mode == 'help':
        words = [a for a in argv if not a.startswith('-') and not re.search(r'[…\[<A-Z]', a)]
        argv = words[:3 if words[0] == 'bicopter' and words[1] in ('bag', 'msp', 'param') else 2]
        argv.append('--help')
    elif mode.startswith('duration'):
        if '--duration' in argv:
            del argv[argv.index('--duration'):argv.index('--duration') + 2]
        argv += ['--duration', mode.split()[1]]
    bag = _place_bags(command, workdir, run_bag)
    lease = DomainLease()
    env = _env(lease.domain_id)
    try:
        if mode == 'until-stopped':
            output, status = _until_stopped(argv, workdir, env)
            if status not in (0, 130, -signal.SIGINT):
                return f'exited {status} (Ctrl-C: 0 or 130):\n{output[-3000:]}'
        elif mode == 'held':
            from bicopter_bags.lock import BagLock
            lock = BagLock.acquire(bag, 'recorder node /recorder')
            try:
                status, output = _run(argv, workdir, env)
            finally:
                lock.release()
            expected = 0 if command.text.startswith('bicopter bag info') else 1
            shown = 'Being written' if expected == 0 else 'being written by recorder node'
            if status != expected or shown not in output:
                return f'exited {status} (the doc shows {expected}, "{shown}"):\n{output}'
        else:
            status, output = _run(argv, workdir, env)
            if status != 0:
                return f'exited {status}:\n{output[-3000:]}'
    finally:
        lease.release()
    return f'printed a traceback:\n{output[-3000:]}' if 'Traceback' in output else ''


@pytest.fixture(scope='module')
def outcomes(tmp_path_factory, run_bag):
    """``{command: future of '' or what went wrong}`` of every command that runs, several at a
    time (each mostly waits for a CPU on a busy machine; they share nothing but the synthetic
    bag): every test waits for its own."""
    root = tmp_path_factory.mktemp('doc_commands')
    pool = ThreadPoolExecutor(max_workers=CONCURRENT)
    futures = {}
    for i, c in enumerate(c for c in COMMANDS if how(c)[0] not in ('skip', 'parse')):
        (root / f'{i:03d}').mkdir()
        futures[c] = pool.submit(execute, c, root / f'{i:03d}', run_bag)
    yield futures
    pool.shutdown(cancel_futures=True)


@pytest.mark.timeout(540)  # it may wait for the commands queued before its own
@pytest.mark.parametrize('command', COMMANDS, ids=[c.id for c in COMMANDS])
def test_doc_command(command, request):
    mode, why = how(command)
    where = f'{command.doc}:{command.line}: `{command.text}`'
    if mode == 'skip':
        pytest.skip(why)
    if mode == 'parse':
        error = request.getfixturevalue('parsed')[json.dumps(_argv(command, ROOT)[1:])]
        assert not error, f'{where} does not parse: {error}'
        return
    problem = request.getfixturevalue('outcomes')[command].result()
    assert not problem, f'{where} ({mode}) {problem}'


def test_the_docs_show_commands():
    """The extraction finds the commands (a changed fence syntax would silently test nothing)."""
    docs = {c.doc for c in COMMANDS}
    assert len(COMMANDS) > 40 and {'README.md', 'docs/cli.md', 'docs/bags.md'} <= docs
