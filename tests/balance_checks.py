"""What a balanced push looks like on the full chain, for tests/test_station.py (in one
process) and tests/test_hardware_station.py (through LCM): a helper module, not a test
module."""

import numpy as np

from hid_drake.systems.hid_controller import ControllerStatus


def check_full_chain_balances(run) -> None:
    """The push of ``run`` (a `BalanceRun` of the full chain) was stood as a person
    watching would call it: survived (judged), moved by the push and back, soles neither
    slid nor tilted, CoPs inside the soles, torques within their limits, no tick holding
    or damping, not stopped early."""
    s, log = run.summary, run.log
    assert s["survived"] and s["survival_judged"], s["survival_checks"]
    assert s["max_com_deviation_m"] > 0.005                   # the push did move it
    assert s["recovery_time_s"] is not None
    # soles fixed: neither slip nor tilt
    assert s["max_sole_slip_m"] < 1e-3 and s["max_sole_tilt_deg"] < 1.0
    # CoPs inside the soles (a point contact's reported point sits mid-penetration:
    # a CoP on an edge may read a few micrometres outside)
    assert s["min_cop_margin_m"] > -1e-4
    # torques within the limits: the command and what the actuators deliver
    assert np.all(np.abs(log.joint_torque_command) <= log.torque_limit + 1e-9)
    assert np.all(np.abs(log.joint_torque) <= log.torque_limit)
    counts = s["controller_status_counts"]
    assert counts[ControllerStatus.HOLDING.name] == 0 and counts[ControllerStatus.DAMPING.name] == 0
    assert counts["OK"] > 0
    assert s["stopped"] is None
