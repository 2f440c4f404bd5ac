"""``bicopter VERB …``: dispatch to the verb modules.

Every ``cli/<verb>_verb.py`` is a verb: it has ``HELP`` (one line), ``add_arguments(parser)`` and
``main(args) -> exit status``; dropping a module in adds the verb.

Verbs follow ``ros2``'s syntax where ``ros2`` has the verb (``run``, ``param``, ``topic``,
``node``, ``launch``, ``bag``), so a user's habits carry over.
"""

import argparse
import ast
import functools
import importlib
import os
from pathlib import Path
import signal
import sys

from bicopter_common.env import apply_ros_environment


def verbs():
    """``{verb: module name}`` of every ``*_verb.py`` beside this file (none is imported)."""
    here = Path(__file__).parent
    return {p.stem[:-len('_verb')]: f'{__package__}.{p.stem}'
            for p in sorted(here.glob('*_verb.py'))}


def verb_help(module_name):
    """A verb module's ``HELP`` line, read from its source: listing the verbs imports none of
    them (several pull in numpy, rclpy or the tuning stack, seconds of start-up)."""
    source = Path(__file__).with_name(module_name.rpartition('.')[2] + '.py')
    for statement in ast.parse(source.read_text(encoding='utf-8')).body:
        if isinstance(statement, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'HELP' for t in statement.targets):
            return ast.literal_eval(statement.value)
    return ''


def build_parser(argv=None):
    """The ``bicopter`` parser. With ``argv``, only the verb it names (its first word) gets its
    arguments, so only that verb's module is imported; without, every verb does."""
    parser = argparse.ArgumentParser(
        prog='bicopter', description='Bicopter node graph tools (ros2-style verbs).')
    sub = parser.add_subparsers(dest='verb', metavar='VERB')
    chosen = argv[0] if argv else None
    for name, module_name in verbs().items():
        if argv is not None and name != chosen:
            sub.add_parser(name, help=verb_help(module_name))
            continue
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        p.set_defaults(_module=module_name)
        module.add_arguments(p)
    return parser


def verb_parser(parser, argv):
    """The innermost (sub)parser of the verb ``argv`` names (``bag info`` …), whose usage an
    error about the verb's arguments shows."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for i, word in enumerate(argv):
                if word in action.choices:
                    return verb_parser(action.choices[word], argv[i + 1:])
    return parser


def quiet_on_closed_stdout(entry):
    """``entry`` exits quietly when the reader of stdout has gone (``bicopter … | head``): with
    128 + SIGPIPE, as a process the signal ended (the Python docs' recipe, ``signal`` module)."""
    @functools.wraps(entry)
    def wrapper(argv=None):
        try:
            status = entry(argv)
            sys.stdout.flush()  # what is still buffered fails here, not at interpreter exit
            return status
        except BrokenPipeError:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 128 + signal.SIGPIPE
    return wrapper


@quiet_on_closed_stdout
def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    apply_ros_environment()
    if argv and argv[0] == 'run':  # everything after PKG EXE belongs to the node, as in ros2 run
        from . import run_verb
        return run_verb.run(argv[1:])
    parser = build_parser(argv)
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        verb_parser(parser, argv).error(f'unrecognized arguments: {" ".join(unknown)}')
    if not args.verb:
        parser.print_help()
        return 2
    try:
        return importlib.import_module(args._module).main(args) or 0
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
