"""
`bearing-health` command line: one subcommand per module in ``bearing_health.commands``.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args)``;
``run`` returns an exit status. Errors this package raises on purpose (bad input) print one line
``bearing-health: error: <field> = <value>: <allowed range>`` and exit with status 2.
"""

import argparse
import importlib
import os
import pkgutil
import sys

from bearing_health import commands
from bearing_health.errors import BearingHealthError

PROG = 'bearing-health'
USAGE_ERROR = 2


class OneLineErrorParser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are a single line (no usage dump, no traceback)."""

    def error(self, message):
        """Print one line naming the problem and exit with status 2."""
        self.exit(USAGE_ERROR, f'{self.prog}: error: {message} (see --help)\n')


def command_modules():
    """Return the command modules, in name order."""
    found = []
    for info in pkgutil.iter_modules(commands.__path__):
        if not info.name.startswith('_'):
            found.append(importlib.import_module(f'{commands.__name__}.{info.name}'))
    return sorted(found, key=lambda module: module.NAME)


def build_parser():
    """Build the full argument parser with every subcommand."""
    parser = OneLineErrorParser(
        prog=PROG,
        description='Rolling-element bearing health: kinematic frequencies, quasi-static '
                    'stiffness, multi-body vibration simulation, outer-race spall size '
                    'estimation, bags and reports. Units are in every option name '
                    '(_mm, _n, _rpm, _hz, _deg, _um).',
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', parser_class=OneLineErrorParser)
    sub.required = True
    for module in command_modules():
        child = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP,
                               formatter_class=argparse.ArgumentDefaultsHelpFormatter)
        module.add_arguments(child)
        child.set_defaults(run=module.run)
    return parser


def main(argv=None):
    """Entry point of the `bearing-health` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except BearingHealthError as error:
        print(f'{PROG} {args.command}: error: {error}', file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # The reader went away (e.g. `| head`): not an error of ours, and no traceback.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as error:  # (a file that cannot be written or read: one line, no traceback)
        where = f': {error.filename}' if error.filename else ''
        print(f'{PROG} {args.command}: error: {error.strerror or error}{where}', file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
