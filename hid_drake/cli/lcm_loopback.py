"""``hid-drake lcm-loopback``: the balance experiment with the robot behind LCM, in one
process."""

from hid_drake.cli.balance import run_balance
from hid_drake.cli.lcm_options import memq_url
from hid_drake.cli.scenario_options import add_balance_parser


LOOPBACK_DESCRIPTION = """\
The balance experiment of 'hid-drake balance' with the robot behind LCM, in one
process: the simulated station runs inside a robot stand-in that publishes its
sensors and applies the valve currents it receives, and the controller reads
and commands it through the hardware station (status decoder, safety
supervisor, command encoder) over an in-process memq:// bus. Writes the same
plots, summary.json and log.npz as 'hid-drake balance'; summary.json adds
"lcm": messages, dropped, rejected, safe-mode entries, the supervisor's
transitions and the end-to-end latency (command published -> first status
naming it), median and p99.
"""



def register(sub) -> None:
    p = add_balance_parser(sub, "lcm-loopback",
                           help="the balance experiment through LCM in one process (memq://)",
                           description=LOOPBACK_DESCRIPTION)
    p.add_argument("--lcm-url", type=memq_url, default="memq://hid_drake_loopback",
                   metavar="URL", help="the in-process bus")
    p.set_defaults(run=run)


def run(args) -> int:
    return run_balance(args, through_lcm=True)
