"""``hid-drake envelope``: the push-survival envelope, HID vs baseline."""

import argparse
import math
import sys

from hid_drake.cli.scenario_options import (add_ideal_loop_option, add_push_body_option,
                                            add_robot_options, experiment_scenario,
                                            override_pairs, push_body_flag, scenario_overrides)
from hid_drake.cli.common import (
    HelpFormatter,
    Progress,
    UserError,
    check_output_dir,
    nonnegative_int,
    positive,
    with_robot,
)


ENVELOPE_DESCRIPTION = """\
The push-survival envelope: for the HID (Table II) and the baseline of
Righetti & Schaal 2012 [8], the largest impulse (a 0.1 s push at the pelvis)
survived in each of 8 directions (the full chain unless --ideal-loop), found by
bisection on the force in [0, --force-max] N (--force-max itself tried first).
The trials run on Dask (--engine dask): a LocalCluster of --workers processes on
127.0.0.1 or your cluster's --scheduler; each (controller, direction) submits its
next trial when its previous one finishes, every trial is appended to trials.jsonl
in the run folder as it finishes, and --resume --output-dir RUN_FOLDER runs only the
trials not yet there (in that folder). --engine process-pool: rounds of bisection on
a local process pool, nothing written until the end. The unit of work is the pure
function hid_drake.experiments.envelope.push_trial (scenario -> summary). Writes
envelope.png (polar plot) and summary.json into --output-dir.
"""


def direction_list(text):
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated degrees, got {text!r}") \
            from None
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated degrees, got {text!r}")
    return values


def register(sub) -> None:
    from hid_drake.cli.sweep import add_engine_options
    p = sub.add_parser("envelope", help="push-survival envelope, HID vs baseline (8 directions)",
                       description=ENVELOPE_DESCRIPTION, formatter_class=HelpFormatter)
    p.add_argument("--engine", choices=["dask", "process-pool"], default="dask",
                   help="dask: resumable, every trial on file; process-pool: rounds on a local "
                        "pool (--workers 1: in this process)")
    add_engine_options(p)
    p.add_argument("--force-max", type=positive, default=400.0, metavar="N",
                   help="top of the bisection bracket (N)")
    p.add_argument("--iterations", type=nonnegative_int, default=6, metavar="K",
                   help="bisection steps (resolution force-max / 2^K)")
    p.add_argument("--directions", type=direction_list, metavar="DEG,DEG,...",
                   default=[0, 45, 90, 135, 180, 225, 270, 315],
                   help="push directions (0 forward, 90 left)")
    p.add_argument("--controllers", choices=["both", "hid", "baseline"], default="both")
    add_push_body_option(p)
    add_ideal_loop_option(p)
    add_robot_options(p)
    p.add_argument("--criterion", choices=["standing", "recovered"], default="standing",
                   help="standing: the balance summary's survived (did not fall, settled "
                        "within 1 s of the push with no oscillation, no sole slid > 1 cm or "
                        "tilted > 5 deg, no torque pinned at its limit > 0.2 s); recovered: "
                        "also the CoM back within 1 cm by the end")
    p.add_argument("--settle-time", type=positive, default=2.0, metavar="S",
                   help="simulated time after the push (>= 1.5 s for judged survival; the "
                        "settled verdict judges from 1 s after the push)")
    p.add_argument("--output-dir", default="hid_drake_output/envelope", metavar="DIR",
                   help="where envelope.png and summary.json go")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run, scenario_of=scenario_of,
                   run_variant=lambda args: with_robot(args, args.controllers))


def _settings(args):
    from hid_drake.experiments.envelope import EnvelopeSettings
    return EnvelopeSettings(force_max=args.force_max, iterations=args.iterations,
                            settle_time=args.settle_time, criterion=args.criterion)


def _scenario_fields(args, with_overrides: bool = True) -> dict:
    """The trials' scenario fields: `IDEAL_LOOP` with --ideal-loop, and the overrides of
    --robot, --package, --push-body and --set (`push_scenario` applies them to every
    trial)."""
    from hid_drake.diagrams.scenario import IDEAL_LOOP
    fields = dict(IDEAL_LOOP) if args.ideal_loop else {}
    overrides = override_pairs(_overrides(args))
    if overrides and with_overrides:
        fields["overrides"] = overrides
    return fields


def _overrides(args) -> list:
    return scenario_overrides(args, push_body_flag(args))


def scenario_of(args):
    """The first trial's scenario (the run folder's manifest records it; the other trials
    differ in controller, disturbances.pushes.0.direction_deg and .force)."""
    from hid_drake.experiments.envelope import push_scenario
    controller = "baseline" if args.controllers == "baseline" else "hid"
    settings = _settings(args)
    return experiment_scenario(lambda: push_scenario(
        controller, args.directions[0], settings.force_max, settings,
        **_scenario_fields(args, with_overrides=False)), args, _overrides(args))


def announce(args, controllers) -> None:
    """What runs, said at once (the first progress line comes when a first trial is in)."""
    if not args.quiet:
        cells = len(controllers) * len(args.directions)
        print(f"envelope: {cells} bisections of up to {args.iterations + 1} trials each on the "
              f"{'ideal loop' if args.ideal_loop else 'full chain'} ({args.engine}, "
              f"{args.scheduler or f'{args.workers} worker(s)'}) ...", file=sys.stderr,
              flush=True)


def run(args) -> int:
    from hid_drake.experiments.envelope import survival_envelope, write_envelope_outputs
    output_dir = check_output_dir(args.output_dir)
    settings = _settings(args)
    controllers = ("hid", "baseline") if args.controllers == "both" else (args.controllers,)
    scenario_of(args)   # (a bad flag or field: one line, before anything runs)
    chain = _scenario_fields(args)
    if args.engine == "dask":
        from hid_drake.cli.sweep import open_engine
        from hid_drake.experiments.envelope import envelope_header, push_trial
        header = envelope_header(controllers, args.directions, settings, push_trial, **chain)
        engine, bar = open_engine(args, output_dir, header)
        announce(args, controllers)
        try:
            with engine:
                summary = survival_envelope(controllers, args.directions, settings,
                                            engine=engine, **chain)
        except KeyboardInterrupt:
            if bar is not None:
                bar.done()
            print(f"hid-drake: interrupted; {len(engine.results.records)} trials are in "
                  f"{engine.results.path} (--resume --output-dir {output_dir} runs the rest)",
                  file=sys.stderr)
            return 130
    else:
        if args.scheduler or args.resume or args.dashboard is not None:
            raise UserError("--scheduler, --resume and --dashboard need --engine dask")
        announce(args, controllers)
        bar = None if args.quiet else Progress(sys.stderr)
        summary = survival_envelope(controllers, args.directions, settings, workers=args.workers,
                                    progress=None if bar is None else bar.trials, **chain)
    if bar is not None:
        bar.done()
    paths = write_envelope_outputs(summary, output_dir)
    duration = settings.push_duration
    where = args.scheduler or f"{args.workers} worker(s)"
    print(f"largest survived {duration:g} s push [N] (impulse [N s]); resolution "
          f"{summary['resolution_n']:.1f} N; {summary['num_trials']} trials in "
          f"{summary['wall_time_s']:.0f} s on {where} ({args.engine})")
    if args.engine == "dask":
        print(f"{engine.ran} trials run, {engine.resumed} read from {engine.results.path}")
    print(f"{'direction':>10s}" + "".join(f"{c:>20s}" for c in controllers))
    for d in args.directions:
        key = f"{float(d):g}"
        cells = []
        for c in controllers:
            e = summary["results"][c][key]
            mark = ">=" if e["lower_bound_only"] else ""
            cells.append(f"{mark}{e['max_survived_force_n']:.0f} ({e['max_survived_impulse_ns']:.1f})")
        print(f"{key + ' deg':>10s}" + "".join(f"{cell:>20s}" for cell in cells))
    print("wrote: " + ", ".join(str(p) for p in paths))
    return 0
