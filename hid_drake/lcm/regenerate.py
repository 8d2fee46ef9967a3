"""Regenerate the Python message classes in ``hid_drake/lcm/hid_drake_lcmt`` from the ``.lcm`` files.

The generated package is committed; ``tests/test_lcm_messages.py`` regenerates it into a
temporary directory and fails when the committed copy differs, so after editing a ``.lcm``
file run::

    python -m hid_drake.lcm.regenerate

(after adding a new ``.lcm`` file whose class ``hid_drake/lcm/__init__.py`` imports, run the
file as a script, ``python hid_drake/lcm/regenerate.py``: ``-m`` imports that package first,
which needs the class that is not generated yet).

``lcm-gen`` comes with the pip ``lcm`` package: the real executable sits in the package's
``bin`` directory (``lcm.LCM_BIN_DIR``); the ``lcm-gen`` script next to ``sys.executable`` is
only a launcher for it.  The generated code names the lcm-gen version, so another ``lcm``
release may regenerate a (harmlessly) different header.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["LCM_DIR", "GENERATED_PACKAGE", "lcm_definition_files", "lcm_gen_executable",
           "generate", "regenerate_in_place"]

LCM_DIR = Path(__file__).resolve().parent
GENERATED_PACKAGE = "hid_drake_lcmt"  # the `package` declared in every .lcm file


def lcm_definition_files() -> list[Path]:
    """The ``.lcm`` files of this package, sorted (lcm-gen writes ``__init__.py`` in this order)."""
    return sorted(LCM_DIR.glob("*.lcm"))


def lcm_gen_executable() -> str:
    """Path of the ``lcm-gen`` binary shipped by the pip ``lcm`` package (or on PATH)."""
    import lcm

    candidates = [Path(lcm.LCM_BIN_DIR) / "lcm-gen",
                  Path(sys.executable).parent / "lcm-gen"]
    for candidate in candidates:
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate.resolve())
    found = shutil.which("lcm-gen")
    if found is None:
        raise FileNotFoundError("lcm-gen not found: install the pip package 'lcm' (>= 1.5)")
    return found


def generate(output_dir: str | os.PathLike) -> Path:
    """Runs lcm-gen on every ``.lcm`` file into ``output_dir``; returns the generated package dir.

    ``output_dir`` must not already hold a ``hid_drake_lcmt`` package (lcm-gen would merge
    into its ``__init__.py``).
    """
    output_dir = Path(output_dir)
    package_dir = output_dir / GENERATED_PACKAGE
    if package_dir.exists():
        raise FileExistsError(f"{package_dir} exists; generate into an empty directory")
    files = lcm_definition_files()
    if not files:
        raise FileNotFoundError(f"no .lcm files in {LCM_DIR}")
    subprocess.run([lcm_gen_executable(), "--python", "--ppath", str(output_dir),
                    *map(str, files)], check=True, capture_output=True, text=True)
    return package_dir


def regenerate_in_place() -> Path:
    """Replaces ``hid_drake/lcm/hid_drake_lcmt`` by freshly generated code."""
    target = LCM_DIR / GENERATED_PACKAGE
    with tempfile.TemporaryDirectory() as tmp:
        fresh = generate(tmp)
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(fresh, target)
    return target


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", help="generate here instead of in place")
    args = parser.parse_args(argv)
    path = generate(args.output_dir) if args.output_dir else regenerate_in_place()
    print(f"generated {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
