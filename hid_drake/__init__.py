"""hid_drake: hierarchical inverse dynamics control on Drake.

Implements Herzog, Righetti, Grimminger, Pastor, Schaal, "Experiments with a
hierarchical inverse dynamics controller on a torque-controlled humanoid",
ICRA 2014.
"""

__version__ = "0.1.0"

# The installed distribution holds three folders of this repository: hid_drake/, and
# diagrams/ and models/ as the subpackages hid_drake.diagrams and hid_drake.models
# (pyproject.toml, [tool.setuptools.package-dir]).  When this package is imported from a
# source checkout instead (``python -m pytest`` in the checkout's root puts the checkout
# first on sys.path, ahead of the installed copy), its subpackages are searched in the
# checkout's root too, so that hid_drake.diagrams and hid_drake.models are the checkout's.
# The compiled core (hid_drake._core) exists only in the installed copy: it is searched
# there too.
from pathlib import Path as _Path

_checkout = _Path(__file__).resolve().parent.parent
if (_checkout / "pyproject.toml").is_file() and (_checkout / "diagrams" / "__init__.py").is_file():
    __path__.append(str(_checkout))
    import sys as _sys
    _here = _Path(__file__).resolve().parent
    for _entry in _sys.path:  # the first installed copy with a built core
        _installed = _Path(_entry or ".") / "hid_drake"
        if _installed.resolve() != _here and any(_installed.glob("_core*")):
            __path__.append(str(_installed))
            break
    # (none: not installed, and `import hid_drake._core` says so)
    del _sys, _here, _entry, _installed
del _Path, _checkout
