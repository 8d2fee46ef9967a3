"""Fig. 4 plots: the PNGs exist, are non-trivial, and the toe line is where the paper puts it."""

import numpy as np

from hid_drake.experiments.log import BalanceLog
from hid_drake.experiments.plots import plot_balance, toe_line_in_sole

POLY = np.array([[0.125, 0.045], [-0.125, 0.045], [-0.125, -0.045], [0.125, -0.045]])
MASS = 51.0


def push_response_log():
    """A push from the front (force −x) at t = 1 s: the CoM is knocked backwards and
    returns as a damped oscillation; the CoPs move back in both feet."""
    t = np.arange(0.0, 3.0, 1e-3)
    T = t.size
    s = np.clip(t - 1.0, 0.0, None)
    dx = -0.03 * np.exp(-4.0 * s) * np.sin(9.0 * s)
    ref = np.tile([-0.001, 0.0, 0.748], (T, 1))
    com = ref.copy()
    com[:, 0] += dx
    com[:, 2] += 0.2 * dx**2 / 0.03
    com[:, 1] += 0.1 * dx
    h = np.zeros((T, 6))
    h[:, :3] = MASS * np.gradient(com, t, axis=0)
    h[:, 4] = -2.0 * np.gradient(dx, t)
    cops, preds, pos, rot = {}, {}, {}, {}
    for name, y in (("left_foot", 0.11), ("right_foot", -0.11)):
        cop = np.column_stack([4.0 * dx - 0.002, np.full(T, 0.004 * np.sign(y))])
        cop[(t > 1.05) & (t < 1.08)] = np.nan if name == "right_foot" else cop[(t > 1.05) & (t < 1.08)]
        cops[name] = cop
        preds[name] = cop + np.array([0.008, -0.003])
        pos[name] = np.tile([0.0, y, 0.0], (T, 1))
        rot[name] = np.tile(np.eye(3), (T, 1, 1))
    return BalanceLog(time=t, com=com, com_reference=ref, momentum=h,
                      cop_measured=cops, cop_predicted=preds, sole_position=pos,
                      sole_rotation=rot,
                      support_polygon={"left_foot": POLY, "right_foot": POLY},
                      pelvis_height=np.full(T, 0.9), joint_torque=np.zeros((T, 14)),
                      torque_limit=np.full(14, 100.0),
                      pushes=[(1.0, 0.1, [-150.0, 0.0, 0.0])])


def test_plot_balance_writes_pngs(tmp_path):
    paths = plot_balance(push_response_log(), tmp_path / "plots")
    assert [p.name for p in paths] == ["fig4_timeseries.png", "fig4_cops.png", "fig4.png"]
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        assert len(data) > 20_000, (p, len(data))  # drawn content, not a blank canvas


def test_plot_without_pushes_and_unloaded_foot(tmp_path):
    log = push_response_log()
    log.pushes = []
    log.cop_measured["right_foot"][:] = np.nan  # never loaded: no trace, no crash
    paths = plot_balance(log, tmp_path)
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_toe_line():
    line = toe_line_in_sole(POLY)
    np.testing.assert_allclose(line, [[0.025, -0.045], [0.025, 0.045]])
    assert toe_line_in_sole(POLY, from_tip=1.0) is None
