"""What every ``hid-drake`` command shares: exit codes, the one-line user error, the
argument types, the checks of files and folders before a run, Meshcat, and the one
progress helper (`Progress`)."""

import argparse
import difflib
import logging
import math
import re
import sys
import tempfile
import time
from pathlib import Path


EXIT_SURVIVED, EXIT_FELL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

EXIT_CODES = """\
exit codes:
  0    the robot stood (summary.json "survived": true)
  1    the robot fell, or the simulation failed (e.g. a push so large that
       the state overflows; summary.json "stopped" says when and why)
  2    a user error: bad option, missing or invalid file (nothing simulated)
  130  interrupted by Ctrl-C (what was logged is written)

environment:
  HID_DRAKE_PACKAGE_PATH  NAME=DIR[:NAME=DIR...] folders of URDF packages
                          (package://NAME/...), like --package
"""


class UserError(Exception):
    """A mistake of the user's: printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (no usage block) and do not exit, with
    the closest valid name for a mistyped option or subcommand (``--hlep``: did you
    mean '--help'?)."""

    def error(self, message):
        raise UserError(f"{message}{self._suggestion(message)} (see '{self.prog} --help')")

    def parse_args(self, args=None, namespace=None):
        """As argparse's, but an unknown option is reported by the subcommand's parser
        (its options are the candidates of the suggestion, its name in the message)."""
        argv = sys.argv[1:] if args is None else list(args)
        own_options = [flag for action in self._actions for flag in action.option_strings]
        if self._subparsers and argv and argv[0].startswith("-") and argv[0] not in own_options:
            self.error(f"unrecognized arguments: {argv[0]}")   # before "a command is required"
        args, extras = self.parse_known_args(argv, namespace)
        if extras:
            commands = self._subparsers._group_actions[0].choices if self._subparsers else {}
            parser = commands.get(getattr(args, "command", None), self)
            parser.error(f"unrecognized arguments: {' '.join(extras)}")
        return args

    def _suggestion(self, message: str) -> str:
        unknown = re.match(r"unrecognized arguments: (.*)", message)
        if unknown:
            options = [flag for action in self._actions for flag in action.option_strings]
            for word in unknown.group(1).split():
                if word.startswith("-"):
                    match = difflib.get_close_matches(word.split("=")[0], options, n=1, cutoff=0.6)
                    if match:
                        return f"; did you mean {match[0]}?"
            return ""
        choice = re.match(r"argument (\S+): invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if choice:
            choices = re.findall(r"'([^']*)'", choice.group(3))
            match = difflib.get_close_matches(choice.group(2), choices, n=1, cutoff=0.6)
            if match:
                return f"; did you mean '{match[0]}'?"
        return ""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Option help with its default appended once: not for flags (store_true), not when
    the default is None (the help says what happens then), not when the help already
    names its default."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default is None or action.default is False or "(default" in text \
                or "%(default)" in text:
            return text
        return super()._get_help_string(action)


def _number(text: str, flag_check, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or not flag_check(value):
        raise argparse.ArgumentTypeError(f"must be {what}, got {text}")
    return value


def positive(text):
    return _number(text, lambda v: v > 0, "a positive number")


def nonnegative(text):
    return _number(text, lambda v: v >= 0, "a number >= 0")


def finite(text):
    return _number(text, lambda v: True, "a finite number")


def package_option(text):
    name, sep, folder = text.partition("=")
    if not sep or not name or not folder:
        raise argparse.ArgumentTypeError(f"expected NAME=DIR, got {text!r}")
    return name, folder


def integer_at_least(minimum: int):
    """An argparse type: an integer >= ``minimum``."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value
    return parse


positive_int = integer_at_least(1)
nonnegative_int = integer_at_least(0)


#: How long Meshcat stays up after a run when stdin is not a terminal (a script, a pipe,
#: a notebook's subprocess) and --keep-meshcat is not given [s].
KEEP_MESHCAT_DEFAULT_S = 60.0


def add_run_options(p, output_dir: str, writes: str, realtime_help: str = "0 = as fast as possible",
                    realtime_default=0.0) -> None:
    """The options every simulating command ends with: --realtime-rate, --output-dir
    (``writes``: what goes there), --no-meshcat, --keep-meshcat, --quiet."""
    p.add_argument("--realtime-rate", type=nonnegative, default=realtime_default, metavar="RATE",
                   help=f"target real-time rate; {realtime_help}")
    p.add_argument("--output-dir", default=output_dir, metavar="DIR", help=f"where {writes} go")
    p.add_argument("--no-meshcat", action="store_true", help="run headless, no Meshcat")
    p.add_argument("--keep-meshcat", type=nonnegative, metavar="SECONDS",
                   help="keep Meshcat serving the recording this long after the run (0: close "
                        "at once); default: until Ctrl-C in a terminal, else "
                        f"{KEEP_MESHCAT_DEFAULT_S:g} s")
    p.add_argument("--quiet", action="store_true", help="no progress output while simulating")


def name_or_file(value: str, flag: str, names, what: str, kind: str) -> Path | None:
    """None for one of ``names``, else the existing file ``value`` names; a missing file
    is one UserError (with the closest of ``names`` when ``value`` looks like a name)."""
    from hid_drake.yaml_config import closest
    if value in names:
        return None
    path = Path(value).expanduser()
    if not path.exists():
        if path.suffix in (".yaml", ".yml") or path.parent != Path("."):
            raise UserError(f"{flag} {value}: file not found")
        raise UserError(f"{flag} {value}: unknown {what}{closest(value, names)} "
                        f"(or give a {kind} YAML file)")
    return path


def check_hierarchy(value: str, flag: str) -> None:
    """A preset name, or a hierarchy YAML file that exists and parses."""
    from hid_drake.hierarchy import PRESETS, load_hierarchy
    from hid_drake.yaml_config import ConfigError, read_yaml_file
    path = name_or_file(value, flag, PRESETS, "hierarchy preset", "hierarchy")
    if path is None:
        return
    try:
        read_yaml_file(path, "hierarchy")
        if path.suffix not in (".yaml", ".yml"):
            raise ConfigError("a hierarchy file must end in .yaml or .yml", path)
        load_hierarchy(str(path))
    except ValueError as e:
        raise UserError(f"{flag}: {e}") from None


def check_output_dir(value: str) -> Path:
    """Create ``value`` if needed and prove it writable (before any run)."""
    path = Path(value).expanduser()
    if path.exists() and not path.is_dir():
        raise UserError(f"--output-dir {value}: is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as e:
        raise UserError(f"--output-dir {value}: not writable ({e.strerror or e})") from None
    return path


def check_robot(scenario, args):
    from hid_drake.robots import load_robot_description
    try:
        return load_robot_description(scenario.robot.name, packages=scenario.robot.packages)
    except ValueError as e:
        flag = "--robot" if args.robot else "scenario robot"
        raise UserError(f"{flag} {scenario.robot.name}: {e}") from None


class DropDrakeInfo(logging.Filter):
    """Drops Drake's INFO records (e.g. "Meshcat listening ...", solver notes)."""

    def filter(self, record) -> bool:
        return record.levelno > logging.INFO


class Progress:
    """Progress on a stream (stderr): one line per update, rewritten in place on a terminal.

    Called as ``progress(simulated_time, duration, wall_time)`` by a simulation (the
    experiments' ``progress`` of `hid_drake.experiments.balance.simulate`); its
    `trials` as ``progress.trials(done, total, text)`` by a sweep of runs (envelope,
    compare) as a bar ``[#####.....] 5/16 text  12 s``.
    """

    def __init__(self, stream, width: int = 30):
        self.stream, self.width, self.start = stream, width, time.perf_counter()
        self.tty = stream.isatty() if hasattr(stream, "isatty") else False
        self.printed = False

    def __call__(self, t, duration, wall):
        factor = t / wall if wall > 0 else float("nan")
        self._write(f"simulated {t:6.2f} / {duration:.2f} s   real-time factor {factor:4.2f}x")

    def trials(self, done: int, total: int, text: str = ""):
        filled = int(round(self.width * done / total)) if total else self.width
        self._write(f"[{'#' * filled}{'.' * (self.width - filled)}] {done}/{total} {text}  "
                    f"{time.perf_counter() - self.start:.0f} s")

    def _write(self, line: str):
        self.stream.write(("\r" + line) if self.tty else (line + "\n"))
        self.stream.flush()
        self.printed = True

    def done(self):
        if self.tty and self.printed:
            self.stream.write("\n")
            self.stream.flush()


def open_meshcat(enabled: bool):
    if not enabled:
        return None
    from pydrake.geometry import Meshcat, MeshcatParams
    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    print(f"Meshcat: {meshcat.web_url()}", file=sys.stderr, flush=True)
    return meshcat


#: The Meshcat of the command being run, handed over by `wait_for_meshcat` and kept
#: serving by `keep_meshcat_up` after the command has written its outputs.
_meshcats_to_keep = []


def wait_for_meshcat(meshcat) -> None:
    """Keep ``meshcat`` (None: nothing) serving after the command returns: `main` of
    `hid_drake.cli` then waits (`keep_meshcat_up`) once the run's manifest is written."""
    if meshcat is not None:
        _meshcats_to_keep.append(meshcat)


def keep_meshcat_up(seconds=None, sleep=time.sleep) -> None:
    """Keep the Meshcat handed to `wait_for_meshcat` serving: ``seconds`` long, or (None)
    until Ctrl-C when stdin is a terminal, else `KEEP_MESHCAT_DEFAULT_S`. Ctrl-C ends
    the wait early (the run's exit code stands)."""
    if not _meshcats_to_keep:
        return
    meshcat = _meshcats_to_keep[-1]
    try:
        terminal = sys.stdin is not None and sys.stdin.isatty()
        if seconds is None and terminal:
            print(f"Meshcat keeps serving the recording at {meshcat.web_url()} (replay it "
                  f"there); Ctrl-C to quit.", file=sys.stderr, flush=True)
            while True:
                sleep(3600.0)
        if seconds is None:
            seconds = KEEP_MESHCAT_DEFAULT_S
        if seconds > 0:
            print(f"Meshcat keeps serving the recording at {meshcat.web_url()} for {seconds:g} s "
                  f"(--keep-meshcat SECONDS; Ctrl-C to quit now).", file=sys.stderr, flush=True)
            sleep(seconds)
    except KeyboardInterrupt:
        print("", file=sys.stderr)
    finally:
        _meshcats_to_keep.clear()


def fmt(value, scale: float = 1.0, digits: int = 4) -> str:
    return "n/a" if value is None else f"{value * scale:.{digits}f}"


def run_experiment(args, run):
    """``run(meshcat, progress)`` with Drake's INFO lines dropped, a Meshcat unless
    --no-meshcat and progress on stderr unless --quiet; a ValueError it raises is the
    user's (exit 2). Returns (its result, the Meshcat or None)."""
    drake_logger = logging.getLogger("drake")
    quiet_drake = DropDrakeInfo()
    drake_logger.addFilter(quiet_drake)
    try:
        meshcat = open_meshcat(not args.no_meshcat)
        progress = None if args.quiet else Progress(sys.stderr)
        if progress is not None:   # the diagram takes seconds to build: say so at once
            print("building the simulation (robot, controller, sensors) ...", file=sys.stderr,
                  flush=True)
        try:
            result = run(meshcat, progress)
        except ValueError as e:
            raise UserError(str(e)) from None
        if progress is not None:
            progress.done()
    finally:
        drake_logger.removeFilter(quiet_drake)
    return result, meshcat


def stem(value) -> str:
    """A shipped name as it is, a YAML file by its stem (run folder names)."""
    return Path(str(value)).stem


def with_robot(args, variant: str) -> str:
    """A run folder's ``variant``, and the robot's name when --robot chose one."""
    return f"{variant}-{stem(args.robot)}" if getattr(args, "robot", None) else variant


EXIT_MEANINGS = {EXIT_SURVIVED: "completed",
                 EXIT_FELL: "the robot fell, or the simulation failed",
                 EXIT_USAGE: "user error", EXIT_INTERRUPTED: "interrupted"}


def run_in_own_folder(args, argv, variant: str, scenario_yaml=None) -> int:
    """``args.run(args)`` with ``args.output_dir`` replaced by a new run folder under it
    (`hid_drake.experiments.outputs.new_run_folder`), described by its manifest.json
    (written at the start, completed at the end with the exit status and the files).

    A user error found by the command (exit 2, nothing simulated) leaves no folder
    behind. The folder is printed on stdout at the end.
    """
    import datetime
    import shutil

    from hid_drake.experiments.outputs import MANIFEST_NAME, new_run_folder, source_version, \
        write_manifest
    root = check_output_dir(args.output_dir)
    try:
        folder = new_run_folder(root, args.command, variant)
    except OSError as e:
        raise UserError(f"--output-dir {args.output_dir}: cannot create a run folder "
                        f"({e.strerror or e})") from None
    started = datetime.datetime.now(datetime.timezone.utc)
    options = {k: v for k, v in vars(args).items() if k not in ("run", "scenario_of", "run_variant")}
    manifest = {"manifest_version": 1, "experiment": args.command, "variant": variant,
                "run": folder.name, "command_line": ["hid-drake", *argv], "options": options,
                **source_version(), "scenario_yaml": scenario_yaml,
                "started_utc": started.isoformat(timespec="milliseconds"), "ended_utc": None,
                "wall_time_s": None, "exit_status": None, "exit_meaning": "running", "files": []}
    write_manifest(folder, manifest)
    args.output_dir = str(folder)
    code, meaning = None, None
    try:
        code = args.run(args)
        meaning = EXIT_MEANINGS.get(code, f"exit code {code}")
        return code
    except UserError:
        code, meaning = EXIT_USAGE, EXIT_MEANINGS[EXIT_USAGE]
        raise
    except KeyboardInterrupt:
        code, meaning = EXIT_INTERRUPTED, EXIT_MEANINGS[EXIT_INTERRUPTED]
        raise
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else EXIT_USAGE)
        meaning = EXIT_MEANINGS.get(code, f"exit code {code}")
        raise
    except BaseException as e:
        meaning = f"crashed: {type(e).__name__}: {e}"
        raise
    finally:
        files = sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                       if p.is_file() and p.name != MANIFEST_NAME)
        if code == EXIT_USAGE and not files:
            shutil.rmtree(folder, ignore_errors=True)   # nothing ran: no folder
        else:
            ended = datetime.datetime.now(datetime.timezone.utc)
            manifest.update(ended_utc=ended.isoformat(timespec="milliseconds"),
                            wall_time_s=round((ended - started).total_seconds(), 3),
                            exit_status=code, exit_meaning=meaning, files=files)
            write_manifest(folder, manifest)
            print(f"run folder: {folder}", flush=True)
