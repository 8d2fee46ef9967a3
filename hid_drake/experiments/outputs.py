"""Writing an experiment's outputs: the one way every experiment writes its folder,
its ``summary.json`` and its figures, and the run folders of the ``hid-drake`` commands.

A run of a ``hid-drake`` command writes into a folder of its own under ``--output-dir``
(`new_run_folder`: ``ROOT/<experiment>-<variant>-<UTC time>/``), next to a
``manifest.json`` (`write_manifest`) that says what ran:

========================  ===========================================================
``manifest_version``      1
``experiment``            the command (``balance``, ``track``, ``step``, ...)
``variant``               what distinguishes the run (scene, motion, robot, ...)
``run``                   the folder's name
``command_line``          the arguments, as a list (``argv[0]`` is ``hid-drake``)
``options``               every option's value after parsing
``hid_drake_version``     the package version
``git_commit``            the commit of the source checkout that ran, or null
                          (an installed copy); ``git_dirty`` whether it had changes;
                          ``installed_from`` the URL pip installed it from, or null
``scenario_yaml``         the scenario as run (``Scenario`` as YAML; a command that
                          runs several, the first: e.g. the envelope's first trial)
``started_utc``           ISO 8601; ``ended_utc`` and ``wall_time_s`` once it ended
``exit_status``           the exit code (null while running), ``exit_meaning`` in words
``files``                 the files of the folder when the run ended
========================  ===========================================================

`hid_drake.experiments.report` reads the manifests.
"""

from __future__ import annotations

import datetime
import json
import math
import re
import subprocess
from pathlib import Path

import numpy as np

__all__ = ["MANIFEST_NAME", "json_default", "output_folder", "write_summary", "save_figure",
           "new_run_folder", "write_manifest", "read_manifest", "run_folders",
           "latest_run_folder", "source_version", "null_unjudged", "format_length",
           "format_reduction"]

MANIFEST_NAME = "manifest.json"
MANIFEST_VERSION = 1


def json_default(value):
    """``json.dumps(default=...)`` for numpy (arrays as lists, scalars as Python numbers)
    and dataclasses (a scenario's parts: their fields, a choice's variant with its
    ``kind``, e.g. ``{"kind": "ideal"}``)."""
    import dataclasses
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        kind = getattr(type(value), "kind", None)
        fields = dataclasses.asdict(value)
        return {"kind": kind, **fields} if isinstance(kind, str) else fields
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serializable: {type(value)}")


def output_folder(output_dir) -> Path:
    """``output_dir`` as a Path, created with its parents."""
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    return out


def null_unjudged(summary: dict) -> dict:
    """``summary`` with the values that were not judged set to None (null), in place.

    A balance run whose record ends too soon after the last push
    (``survival_judged: false``) cannot tell a recovery time: its ``recovery_time_s``
    is null, not the 0.0 of "recovered at once"; so is that of a run without a push
    (``scenario.disturbances.pushes`` empty: nothing to recover from). Nested summaries (e.g. the
    runs of a model-error summary) are treated the same way.
    """
    no_push = isinstance(summary.get("scenario"), dict) and summary["scenario"].get("pushes") == []
    if "recovery_time_s" in summary and (summary.get("survival_judged") is False or no_push):
        summary["recovery_time_s"] = None
    for value in summary.values():
        if isinstance(value, dict):
            null_unjudged(value)
    return summary


def write_summary(summary: dict, output_dir) -> Path:
    """``output_dir``/summary.json: ``summary`` indented, numpy values as plain JSON,
    values that were not judged as null (`null_unjudged`, applied to ``summary``)."""
    path = output_folder(output_dir) / "summary.json"
    null_unjudged(summary)
    path.write_text(json.dumps(summary, indent=2, default=json_default) + "\n")
    return path


def format_length(meters, signed: bool = False) -> str:
    """A length with two significant digits: in mm from 1 mm, in µm below ("4.2 mm",
    "0.58 mm" is "580 µm", "0.31 µm", "120 mm"); "n/a" for None or NaN."""
    if meters is None or (isinstance(meters, float) and math.isnan(meters)):
        return "n/a"
    value = float(meters)
    if value == 0.0:
        return "0 mm"
    scale, unit = (1e3, "mm") if abs(value) >= 1e-3 else (1e6, "µm")
    scaled = value * scale
    digits = 1 - math.floor(math.log10(abs(scaled)))      # two significant digits
    text = f"{round(scaled, digits):.{max(0, digits)}f} {unit}"
    return ("+" + text) if signed and value > 0 else text


def format_reduction(fraction: float) -> str:
    """A relative reduction in words: 0.4 is "40 % less", -0.08 is "8 % more"."""
    percent = 100.0 * float(fraction)
    return f"{abs(percent):.0f} % {'less' if percent >= 0 else 'more'}"


def save_figure(fig, path, dpi) -> Path:
    """Save the matplotlib figure ``fig`` to ``path`` (its folder created) and close it."""
    import matplotlib.pyplot as plt
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


# ------------------------------------------------------------------- run folders

def _slug(text: str) -> str:
    """``text`` as a piece of a folder name: letters, digits, ``_`` and ``.`` only."""
    return re.sub(r"[^A-Za-z0-9_.]+", "_", str(text)).strip("_.") or "run"


def new_run_folder(root, experiment: str, variant: str = "", now=None) -> Path:
    """A new, empty folder ``root/<experiment>-<variant>-<YYYYmmdd-HHMMSS>`` (UTC),
    created; a second run in the same second gets ``-2``, ``-3``, ... appended."""
    now = now or datetime.datetime.now(datetime.timezone.utc)
    parts = [_slug(experiment)] + ([_slug(variant)] if variant else []) + \
        [now.strftime("%Y%m%d-%H%M%S")]
    base = Path(root) / "-".join(parts)
    Path(root).mkdir(parents=True, exist_ok=True)
    for n in range(1, 1000):
        folder = base if n == 1 else base.with_name(f"{base.name}-{n}")
        try:
            folder.mkdir()
            return folder
        except FileExistsError:
            continue
    raise FileExistsError(f"{base}: 999 runs in one second")


def source_version() -> dict:
    """``hid_drake_version``, ``git_commit`` / ``git_dirty`` of the git checkout the
    running package lives in (null when it is an installed copy, or git is missing), and
    ``installed_from``: the URL pip installed the package from (its ``direct_url.json``;
    that checkout may have changed since), or null."""
    import importlib.metadata

    import hid_drake
    package = Path(hid_drake.__file__).resolve().parent
    info = {"hid_drake_version": hid_drake.__version__, "git_commit": None, "git_dirty": None,
            "installed_from": None}
    try:
        direct = importlib.metadata.distribution("hid_drake").read_text("direct_url.json")
        info["installed_from"] = json.loads(direct).get("url") if direct else None
    except (importlib.metadata.PackageNotFoundError, ValueError, AttributeError):
        pass
    try:
        commit = subprocess.run(["git", "-C", str(package), "rev-parse", "HEAD"],
                                capture_output=True, text=True, timeout=10)
        if commit.returncode == 0:
            info["git_commit"] = commit.stdout.strip()
            status = subprocess.run(["git", "-C", str(package), "status", "--porcelain",
                                     "--untracked-files=no"],
                                    capture_output=True, text=True, timeout=10)
            info["git_dirty"] = bool(status.stdout.strip()) if status.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def write_manifest(folder, manifest: dict) -> Path:
    """``folder``/manifest.json (written whole, replacing an earlier one)."""
    path = Path(folder) / MANIFEST_NAME
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(manifest, indent=2, default=json_default) + "\n")
    tmp.replace(path)
    return path


def read_manifest(folder) -> dict | None:
    """The manifest of a run folder, or None if it has none (or not a valid one)."""
    path = Path(folder) / MANIFEST_NAME
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(manifest, dict) or "experiment" not in manifest:
        return None
    return manifest


def run_folders(root) -> list[tuple[Path, dict]]:
    """(folder, manifest) of every run folder under ``root`` (recursively), oldest
    first (by the manifest's ``started_utc``)."""
    found = []
    for path in Path(root).expanduser().rglob(MANIFEST_NAME):
        manifest = read_manifest(path.parent)
        if manifest is not None:
            found.append((path.parent, manifest))
    return sorted(found, key=lambda item: (str(item[1].get("started_utc", "")), str(item[0])))


def latest_run_folder(root, experiment: str | None = None) -> Path:
    """The folder of the most recently started run under ``root`` (of ``experiment``,
    e.g. "balance", if given); FileNotFoundError if there is none."""
    runs = [folder for folder, manifest in run_folders(root)
            if experiment is None or manifest["experiment"] == experiment]
    if not runs:
        what = f"{experiment} run" if experiment else "run"
        raise FileNotFoundError(f"no {what} folder (with a {MANIFEST_NAME}) under {root}")
    return runs[-1]
