"""Where the shipped models live, and a Drake PackageMap that resolves them.

The models ship inside the distribution as the Python package
``hid_drake.models`` (the repository's top-level ``models/`` folder), with a
Drake ``package.xml`` naming the package ``hid_drake_models`` so that
``package://hid_drake_models/...`` URIs resolve in any install.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

MODELS_PACKAGE_NAME = "hid_drake_models"


def models_dir() -> Path:
    """The folder that holds the robot models and their package.xml."""
    return Path(str(importlib.resources.files("hid_drake.models")))


def diagrams_dir() -> Path:
    """The folder that holds the scenario YAML files."""
    return Path(str(importlib.resources.files("hid_drake.diagrams")))


def model_url(relative_path: str) -> str:
    """A ``package://`` URL for a file under ``models/``."""
    return f"package://{MODELS_PACKAGE_NAME}/{relative_path}"


def add_models_package(parser) -> None:
    """Register ``hid_drake_models`` with a Drake ``Parser``'s package map."""
    package_map = parser.package_map()
    if not package_map.Contains(MODELS_PACKAGE_NAME):
        package_map.Add(MODELS_PACKAGE_NAME, str(models_dir()))
