"""Writing an experiment's outputs: the one way every experiment writes its folder,
its ``summary.json`` and its figures."""

import json
from pathlib import Path

import numpy as np

__all__ = ["json_default", "output_folder", "write_summary", "save_figure"]


def json_default(value):
    """``json.dumps(default=...)`` for numpy: arrays as lists, scalars as Python numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"not JSON serializable: {type(value)}")


def output_folder(output_dir) -> Path:
    """``output_dir`` as a Path, created with its parents."""
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    return out


def write_summary(summary: dict, output_dir) -> Path:
    """``output_dir``/summary.json: ``summary`` indented, numpy values as plain JSON."""
    path = output_folder(output_dir) / "summary.json"
    path.write_text(json.dumps(summary, indent=2, default=json_default) + "\n")
    return path


def save_figure(fig, path, dpi) -> Path:
    """Save the matplotlib figure ``fig`` to ``path`` (its folder created) and close it."""
    import matplotlib.pyplot as plt
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
