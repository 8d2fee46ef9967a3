"""``hid-drake sweep``: a grid sweep over scenario fields on Dask, resumable; and the
Dask options the envelope shares (`add_engine_options`, `open_engine`)."""

import argparse
import sys
from pathlib import Path

from hid_drake.cli.common import HelpFormatter, Progress, UserError, check_output_dir, positive_int
from hid_drake.cli.scenario_options import add_robot_options, apply_flag_overrides, scenario_overrides


SWEEP_DESCRIPTION = """\
A sweep over scenario fields: every combination of the --set values is one trial
(a balance run of the base scenario with those fields, headless, judged by the
balance metrics), run on Dask distributed: a LocalCluster of --workers processes
on 127.0.0.1, or your cluster's scheduler (--scheduler). Each finished trial is
appended to DIR/trials.jsonl as it arrives (JSON lines: key, fields, summary,
worker, wall time); --resume runs only the trials missing from that file (after
Ctrl-C, a crash or a lost cluster), and a worker lost mid-sweep is replaced by
the scheduler. Then DIR/summary.json and DIR/sweep.png: a line plot of --metric
over one swept field, a heat map over two (falls marked). --plot FILE redraws
the figure from a results file alone.

FIELD is a dotted path into the scenario (schema: Scenario in
hid_drake/diagrams/scenario.py; list entries by index), e.g.
  --set disturbances.pushes.0.force=60,90,120 --set disturbances.pushes.0.direction_deg=0,90
  --set environment.friction=0.5,1.0  --set model_error.mass_scale=0.9,1.1
  --set controller.hierarchy=table2_balance,my_gains.yaml  --set sensors.seed=1,2,3
A --set with one value changes the base scenario only (e.g. --set experiment.duration=2).
The base scenario is the full chain (hydraulics, realistic sensors, estimator)
unless its fields say otherwise. Seeds are scenario fields, so a trial's result
does not depend on the worker it ran on.
"""


def add_engine_options(p) -> None:
    """--workers, --scheduler, --dashboard, --resume (the Dask engine of a sweep)."""
    import os
    p.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, metavar="N",
                   help="worker processes of the LocalCluster (without --scheduler)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler (e.g. tcp://10.0.0.5:8786) instead of a "
                        "LocalCluster; its workers need hid_drake installed")
    p.add_argument("--dashboard", nargs="?", const="127.0.0.1:8787", metavar="HOST:PORT",
                   help="serve the LocalCluster's Dask dashboard (on 127.0.0.1 or localhost "
                        "only) and print its link (default: off)")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in --output-dir: run only the trials not yet in its "
                        "trials.jsonl (the same options as the first run)")


def open_engine(args, output_dir: Path, header: dict):
    """The `DaskSweep` the engine options describe, writing output_dir/trials.jsonl,
    with progress on stderr unless --quiet (returns (engine, progress bar or None))."""
    try:
        from hid_drake.experiments.sweep import DaskSweep
        import distributed  # noqa: F401
    except ImportError:
        raise UserError("the Dask engine needs dask.distributed: pip install 'hid-drake[sweeps]'") \
            from None
    if args.dashboard is not None and args.scheduler:
        raise UserError("--dashboard is for the LocalCluster; your scheduler serves its own")
    if args.dashboard is not None and not args.dashboard.startswith(("127.0.0.1:", "localhost:")):
        raise UserError(f"--dashboard {args.dashboard}: listens on 127.0.0.1 or localhost only")
    results = output_dir / "trials.jsonl"
    if args.resume and not results.exists():
        raise UserError(f"--resume: {results} does not exist (nothing to resume)")
    bar = None if args.quiet else Progress(sys.stderr)
    try:
        engine = DaskSweep(results, header, scheduler=args.scheduler, workers=args.workers,
                           dashboard=args.dashboard, resume=args.resume,
                           progress=None if bar is None else bar.trials)
    except ValueError as e:
        raise UserError(f"--resume: {e}") from None
    return engine, bar


def register(sub) -> None:
    p = sub.add_parser("sweep", help="a sweep over scenario fields on Dask (resumable)",
                       description=SWEEP_DESCRIPTION, formatter_class=HelpFormatter)
    p.add_argument("--scenario", default="balance_push", metavar="NAME|YAML",
                   help="the base scenario: a shipped one or a scenario YAML file")
    p.add_argument("--set", action="append", default=[], dest="assignments",
                   metavar="FIELD=V[,V...]", help="a scenario field and its values; repeatable")
    add_robot_options(p, robot_help="the robot of every trial (a shipped robot or your "
                                    "robot's YAML); default: the base scenario's",
                      with_set=False)
    p.add_argument("--metric", default="max_com_deviation_m", metavar="KEY",
                   help="the trial summary's number to plot (e.g. max_sole_slip_m, "
                        "min_cop_margin_m, recovery_time_s, survived)")
    p.add_argument("--plot", metavar="FILE",
                   help="only redraw the figure of a results file (trials.jsonl) into "
                        "--output-dir; no trials run")
    add_engine_options(p)
    p.add_argument("--output-dir", default="hid_drake_output/sweep", metavar="DIR",
                   help="where trials.jsonl, summary.json and sweep.png go")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(run=run)


def _plot(results: Path, output_dir: Path, metric: str) -> Path:
    from hid_drake.experiments.sweep import plot_sweep
    try:
        return plot_sweep(results, output_dir / "sweep.png", metric)
    except ValueError as e:
        raise UserError(str(e)) from None


def run(args) -> int:
    output_dir = check_output_dir(args.output_dir)
    if args.plot:
        if args.assignments or args.resume:
            raise UserError("--plot FILE only redraws a figure: no --set or --resume with it")
        path = Path(args.plot).expanduser()
        if not path.is_file():
            raise UserError(f"--plot {args.plot}: file not found")
        print(f"wrote: {_plot(path, output_dir, args.metric)}")
        return 0
    if not args.assignments:
        raise UserError("give at least one --set FIELD=VALUE[,VALUE...] (or --plot FILE)")
    from hid_drake.experiments.envelope import TRIAL_KEYS
    if args.metric not in TRIAL_KEYS:
        from hid_drake.yaml_config import closest
        raise UserError(f"--metric {args.metric}: not a trial summary key"
                        f"{closest(args.metric, TRIAL_KEYS)}")

    from hid_drake.cli.scenario_options import scenario_path
    from hid_drake.diagrams.scenario import load_scenario
    from hid_drake.experiments.envelope import push_trial
    from hid_drake.experiments.outputs import write_summary
    from hid_drake.experiments.sweep import (grid_header, grid_trials, parse_assignment, run_grid,
                                             sweep_summary)
    path = scenario_path(args.scenario)
    try:
        base = load_scenario(path)
    except ValueError as e:
        raise UserError(f"--scenario: {e}") from None
    apply_flag_overrides(base, scenario_overrides(args))
    base.experiment.meshcat = False
    try:
        assignments = [parse_assignment(text) for text in args.assignments]
        trials = grid_trials(base, assignments)
    except ValueError as e:
        raise UserError(f"--set {' '.join(str(e).split())}") from None
    swept = [f for f, v in assignments if len(v) > 1]
    if len(swept) > 2:
        print(f"note: {len(swept)} swept fields: summary.json has them all, sweep.png is drawn "
              f"for 1 or 2 only", file=sys.stderr)
    header = grid_header(base, assignments, "hid_drake.experiments.envelope.push_trial")
    engine, bar = open_engine(args, output_dir, header)
    try:
        with engine:
            records = run_grid(engine, trials, push_trial)
    except KeyboardInterrupt:
        if bar is not None:
            bar.done()
        print(f"hid-drake: interrupted; {len(engine.results.records)} of {len(trials)} trials "
              f"are in {engine.results.path} (--resume runs the rest)", file=sys.stderr)
        return 130
    if bar is not None:
        bar.done()
    summary = sweep_summary(header, records)
    written = [engine.results.path, write_summary(summary, output_dir)]
    if len(swept) in (1, 2):
        written.append(_plot(engine.results.path, output_dir, args.metric))
    print(f"{len(records)} trials ({engine.ran} run, {engine.resumed} from the file), "
          f"{summary['num_survived']} survived")
    for r in records:
        s = r["summary"]
        value = s.get(args.metric)
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"  {r['key']:50s} {'survived' if s.get('survived') else 'FELL':8s} "
              f"{args.metric} {shown}")
    print("wrote: " + ", ".join(str(p) for p in written))
    return 0
