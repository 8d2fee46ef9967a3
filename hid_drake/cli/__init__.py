"""The ``hid-drake`` command line: one module per subcommand.

Each command module has ``register(sub)``, which adds its subparser (flags, help) and
sets its ``run(args) -> int`` as the parser's default; `main` parses and calls it.  A
new command is one module and one entry in `COMMANDS`.

Every user error (a bad flag value, a missing or broken file, an unknown key) is
reported as one line on stderr naming the flag or the file and key, with exit code 2,
before anything is simulated (`hid_drake.cli.common.UserError`). ``main(argv)`` returns
the exit code instead of exiting, so tests call it directly.
"""

import argparse
import sys

from hid_drake.cli import (
    balance,
    compare,
    envelope,
    hardware,
    lcm_loopback,
    model_error,
    report,
    robot_sim,
    robots,
    step,
    sweep,
    track,
)
from hid_drake.cli.common import (
    EXIT_CODES,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    HelpFormatter,
    Parser,
    UserError,
)

__all__ = ["COMMANDS", "build_parser", "main"]

DESCRIPTION = """\
Hierarchical inverse dynamics control of a torque-controlled biped on Drake
(Herzog et al., ICRA 2014): the paper's experiments in simulation (balance, track,
step, envelope, compare, model-error; report collects their numbers), and the
controller over LCM (hardware, robot-sim, lcm-loopback; README: 'Deployment').
'hid-drake COMMAND --help' describes each.
"""


#: The subcommands, in the order of ``hid-drake --help``.
COMMANDS = (balance, track, step, envelope, sweep, compare, model_error, report, robots, hardware,
            robot_sim, lcm_loopback)


def build_parser() -> argparse.ArgumentParser:
    """The ``hid-drake`` parser: one subcommand per module of `COMMANDS`."""
    parser = Parser(prog="hid-drake", description=DESCRIPTION, epilog=EXIT_CODES,
                    formatter_class=HelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except SystemExit as e:  # --help
        return e.code if isinstance(e.code, int) else 0
    except UserError as e:
        print(f"hid-drake: error: {' '.join(str(e).split())}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:  # before the simulation started: nothing to write
        print("hid-drake: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED

