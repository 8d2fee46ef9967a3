"""Send the operator's reset to a running ``hid-drake hardware``::

    python -m hid_drake.lcm.reset --lcm-url udpm://239.255.76.67:7667?ttl=0 [--controller-id ID]

The controller's safety supervisor leaves its latched damp mode when all is clear (README,
"Deployment": the reset holds for 0.1 s; after a robot restart it also lets the controller
lock onto the new robot instance).  ``--controller-id`` (printed by ``hid-drake hardware`` at
start) addresses one controller; the default 0 resets any on the bus.
"""

from __future__ import annotations

import argparse
import sys
import time

from hid_drake.lcm import DEFAULT_RESET_CHANNEL, MAX_INSTANCE_ID, lcmt_hydraulic_robot_reset

__all__ = ["make_reset_message", "send_reset", "main"]


def make_reset_message(controller_id: int = 0, utime: int | None = None):
    if not 0 <= int(controller_id) <= MAX_INSTANCE_ID:
        raise ValueError(f"controller_id must be in [0, 2**63), got {controller_id}")
    msg = lcmt_hydraulic_robot_reset()
    msg.utime = int(time.time() * 1e6) if utime is None else int(utime)
    msg.controller_id = int(controller_id)
    return msg


def send_reset(lcm, controller_id: int = 0, channel: str = DEFAULT_RESET_CHANNEL) -> None:
    """Publishes one reset request on ``lcm`` (a DrakeLcm)."""
    lcm.Publish(channel, make_reset_message(controller_id).encode())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lcm-url", required=True, help="the controller's LCM bus")
    parser.add_argument("--controller-id", type=int, default=0,
                        help="the controller to reset (0: any)")
    parser.add_argument("--channel", default=DEFAULT_RESET_CHANNEL)
    args = parser.parse_args(argv)
    from pydrake.lcm import DrakeLcm
    try:
        send_reset(DrakeLcm(args.lcm_url), args.controller_id, args.channel)
    except (ValueError, RuntimeError) as e:
        print(f"reset: {e}", file=sys.stderr)
        return 2
    print(f"reset sent on {args.channel} at {args.lcm_url}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
