"""The push-survival envelope: bisection, the engine-agnostic map, and the
ranking of the HID above the baseline [8] in the sagittal directions."""

from __future__ import annotations

import json
import pickle

import pytest

from hid_drake.cli import main as cli_main
from hid_drake.diagrams.scenario import IDEAL_LOOP
from hid_drake.experiments.envelope import (
    SAGITTAL_DIRECTIONS_DEG,
    EnvelopeSettings,
    push_scenario,
    push_trial,
    survival_envelope,
    write_envelope_outputs,
)

#: A made-up robot that survives pushes below a threshold that depends on the
#: controller and the direction (N).
THRESHOLDS = {("hid", 0.0): 237.0, ("hid", 90.0): 151.0, ("baseline", 0.0): 180.5,
              ("baseline", 90.0): 500.0}


def threshold_trial(scenario) -> dict:
    push = scenario.disturbances.pushes[0]
    return {"survived": push.force < THRESHOLDS[(scenario.controller.name, push.direction_deg)]}


def test_bisection_brackets_every_threshold():
    """With a known threshold the bisection ends with survived < threshold <= fell and
    fell - survived = force_max / 2^iterations; a threshold above force_max gives a
    lower bound only. The sweep goes through any map (here the built-in one)."""
    settings = EnvelopeSettings(force_max=400.0, iterations=5)
    calls = []

    def recording_map(fn, scenarios):
        calls.append(len(scenarios))
        return map(fn, scenarios)

    summary = survival_envelope(("hid", "baseline"), (0.0, 90.0), settings,
                                map_fn=recording_map, trial=threshold_trial)
    # one call per round, each with every (controller, direction)
    assert calls == [4] * 6
    resolution = 400.0 / 2**5
    for (controller, direction), threshold in THRESHOLDS.items():
        e = summary["results"][controller][f"{direction:g}"]
        if threshold > 400.0:
            assert e["lower_bound_only"] and e["max_survived_force_n"] == 400.0
            continue
        assert e["max_survived_force_n"] < threshold <= e["min_fallen_force_n"]
        assert e["min_fallen_force_n"] - e["max_survived_force_n"] == pytest.approx(resolution)
        assert e["max_survived_impulse_ns"] == pytest.approx(0.1 * e["max_survived_force_n"])
    assert summary["hid_minus_baseline_force_n"]["0"] > 0


def test_survival_criteria():
    """standing = the balance summary's survived (upright, settled, feet in place: the
    metrics decide, see test_metrics); recovered = that and the CoM back within 1 cm."""
    from hid_drake.experiments.envelope import trial_passed
    clean = {"survived": True, "recovery_time_s": 0.6}
    unsettled = dict(clean, survived=False)       # e.g. a limit cycle, a slid foot
    assert trial_passed(clean) and not trial_passed(unsettled)
    assert trial_passed(clean, "recovered") and not trial_passed(unsettled, "recovered")
    assert not trial_passed(dict(clean, recovery_time_s=None), "recovered")
    assert trial_passed(dict(clean, recovery_time_s=None), "standing")
    with pytest.raises(ValueError, match="criterion"):
        trial_passed(clean, "upright")
    with pytest.raises(ValueError, match="criterion"):
        EnvelopeSettings(criterion="upright").validate()


def test_trial_is_a_pure_function_of_a_picklable_scenario():
    settings = EnvelopeSettings(push_start=0.2, settle_time=0.2)
    scenario = push_scenario("hid", 45.0, 80.0, settings)
    copy = pickle.loads(pickle.dumps(scenario))
    assert copy == scenario
    odd = push_scenario("hid", 45.0, 80.0, settings)
    odd.plant.time_step = 1.0 / 3000   # Drake's configs travel as YAML, exactly
    assert pickle.loads(pickle.dumps(odd)).plant.time_step == 1.0 / 3000
    assert (scenario.actuation.kind, scenario.estimator.kind, scenario.sensors.kind) == \
        ("hydraulic", "leg_kinematics", "realistic")   # the full chain by default
    assert push_scenario("hid", 0.0, 1.0, settings, **IDEAL_LOOP).actuation.kind == "ideal"
    first, second = push_trial(scenario), push_trial(copy)
    assert first["survived"] == second["survived"]
    assert first["max_com_deviation_m"] == second["max_com_deviation_m"]
    assert json.dumps(first)  # JSON-able


@pytest.mark.slow  # four closed-loop runs in two processes: ~160 s on 2 cores
def test_hid_ranks_above_the_baseline_in_the_sagittal_directions(tmp_path):
    """The coarsest bisection (one step in [0, 420] N: a 210 N push) in two processes:
    forward and backward, the HID survives a larger push than the baseline (the
    baseline of [8], with its outer CoM loop, survives 200 N but not 210 N). The ideal
    loop, explicitly: a comparison of the two controllers alone."""
    settings = EnvelopeSettings(force_max=420.0, iterations=1, check_force_max=False)
    progress = []
    summary = survival_envelope(("hid", "baseline"), SAGITTAL_DIRECTIONS_DEG, settings,
                                workers=2, progress=lambda done, total, text:
                                progress.append((done, total)), **IDEAL_LOOP)
    assert progress[-1] == (4, 4)
    for direction in ("0", "180"):
        hid = summary["results"]["hid"][direction]["max_survived_force_n"]
        baseline = summary["results"]["baseline"][direction]["max_survived_force_n"]
        assert hid > baseline, (direction, hid, baseline)
    paths = write_envelope_outputs(summary, tmp_path)
    assert all(p.stat().st_size > 1000 for p in paths)


def test_cli_rejects_bad_envelope_options(tmp_path, capsys):
    assert cli_main(["envelope", "--workers", "0", "--output-dir", str(tmp_path)]) == 2
    assert "--workers" in capsys.readouterr().err
    assert cli_main(["envelope", "--directions", "0,north", "--output-dir", str(tmp_path)]) == 2


def test_cli_passes_the_loop_and_the_criterion_to_the_sweep(tmp_path, monkeypatch):
    """--ideal-loop makes every trial run the ideal loop (the default: the full chain),
    --criterion reaches the settings (the sweep itself replaced by a recorder: the
    flags, not the physics)."""
    import hid_drake.experiments.envelope as envelope
    seen = {}

    def recorder(controllers, directions, settings, workers=None, progress=None, engine=None,
                 **fields):
        seen.update(fields, criterion=settings.criterion)
        return survival_envelope(controllers, directions, settings, map_fn=lambda f, xs: map(f, xs),
                                 trial=threshold_trial)

    monkeypatch.setattr(envelope, "survival_envelope", recorder)
    assert cli_main(["envelope", "--ideal-loop", "--criterion", "recovered", "--directions", "0",
                     "--iterations", "1", "--quiet", "--output-dir", str(tmp_path)]) == 0
    assert seen == {**IDEAL_LOOP, "criterion": "recovered"}
    seen.clear()
    assert cli_main(["envelope", "--directions", "0", "--iterations", "1", "--quiet",
                     "--output-dir", str(tmp_path)]) == 0
    assert seen == {"criterion": "standing"}
