"""Overriding a scenario's fields from text: the one way the command line and the
sweeps change a `Scenario`.

`set_field` sets one dotted field of a scenario's sections
(``disturbances.pushes.0.force``, ``plant.time_step``, ``actuation.substeps``,
``robot.packages.NAME``; a choice by its variant's kind, ``actuation=ideal``), converting
the text to the field's type; `apply_overrides` sets a list of them. ``hid-drake``'s flags
(``--duration 2`` is ``experiment.duration=2``) and ``--set FIELD=VALUE``
(`hid_drake.cli.scenario_options`), and ``hid-drake sweep``'s grid
(`hid_drake.experiments.sweep`), all go through `set_field`.
"""

import dataclasses
from typing import Optional

import yaml

from hid_drake.diagrams.scenario import CHOICES, REMOVED_SCENARIO_KEYS, Scenario
from hid_drake.yaml_config import closest

__all__ = ["set_field", "apply_overrides"]


def _field_names(obj) -> list[str]:
    if dataclasses.is_dataclass(obj):
        return [f.name for f in dataclasses.fields(obj)]
    fields = getattr(type(obj), "__fields__", None)  # Drake's configs
    return [f.name for f in fields] if fields is not None else []


def _convert(path: str, current, text: str, variants: Optional[dict] = None):
    """``text`` as a value of the type of ``current`` (ValueError naming ``path``); for a
    choice (``variants``: kind -> class), the default variant of the kind named."""
    if variants is not None:
        if text not in variants:
            raise ValueError(f"{path}: no variant {text!r}{closest(text, variants)}")
        return current if type(current) is variants[text] else variants[text]()
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = text
    if isinstance(current, bool):
        if isinstance(value, bool):
            return value
        raise ValueError(f"{path}: expected true or false, got {text!r}")
    if isinstance(current, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{path}: expected a number, got {text!r}")
        if isinstance(current, int) and not float(value).is_integer():
            raise ValueError(f"{path}: expected an integer, got {text!r}")
        return type(current)(value)
    if isinstance(current, str):
        return text
    kind = "unset (None) here" if current is None else f"a {type(current).__name__}, not one value"
    raise ValueError(f"{path}: is {kind}; set one of its entries (e.g. {path}.NAME or {path}.0)")


def _dict_value(text: str):
    """A new entry of a mapping field: a number if ``text`` is one, else the text."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else text


def set_field(scenario: Scenario, path: str, text: str):
    """Set the dotted field ``path`` of ``scenario`` (``experiment.duration``,
    ``disturbances.pushes.0.force``, ``model_error.mass_scale``, ``actuation.substeps``,
    ``robot.packages.NAME``) to ``text`` converted to the field's type (a new entry of a
    mapping: a number or the text); a choice (``actuation``, ``estimator``, ``sensors``)
    takes a variant's kind (``actuation=ideal``: a default `IdealActuation`). Returns the
    value set. A key of the older flat scenario (``duration``, ``pushes.0.force``) is an
    error naming its new key (`REMOVED_SCENARIO_KEYS`).

    The one way a scenario is overridden from text: the command line's flags and
    ``--set``, and the sweeps. An unknown field (with the closest name), an index out
    of range or a value of the wrong type is a ValueError naming the field."""
    parts = path.split(".")
    if not path or not all(parts):
        raise ValueError(f"{path!r}: not a field path (e.g. disturbances.pushes.0.force, "
                         f"environment.friction)")
    obj, where = scenario, "scenario"
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(obj, list):
            if not part.isdigit() or int(part) >= len(obj):
                raise ValueError(f"{path}: {where} is a list of {len(obj)}; no entry {part!r}")
            if last:
                obj[int(part)] = value = _convert(path, obj[int(part)], text)
                return value
            obj, where = obj[int(part)], f"{where}.{part}"
            continue
        if isinstance(obj, dict):   # packages.NAME, model_error.link_mass_scales.NAME, ...
            if not last:
                if part not in obj:
                    raise ValueError(f"{path}: {where} has no entry {part!r}")
                obj, where = obj[part], f"{where}.{part}"
                continue
            obj[part] = value = _convert(path, obj[part], text) if part in obj else _dict_value(text)
            return value
        names = _field_names(obj)
        if part not in names:
            hint = REMOVED_SCENARIO_KEYS.get(part) if obj is scenario else None
            raise ValueError(f"{path}: {where} has no field {part!r}" +
                             (f" ({hint})" if hint else closest(part, names)))
        if last:
            variants = CHOICES.get(part) if obj is scenario else None
            if obj is scenario and variants is None and part in REMOVED_SCENARIO_KEYS:
                raise ValueError(f"{path}: scenario.{part} is a section "   # robot=..., hardware=...
                                 f"({REMOVED_SCENARIO_KEYS[part]})")
            value = _convert(path, getattr(obj, part), text, variants)
            setattr(obj, part, value)
            return value
        obj, where = getattr(obj, part), f"{where}.{part}"
    raise AssertionError("unreachable")


def apply_overrides(scenario: Scenario, overrides) -> Scenario:
    """`set_field` for each ``(field, text)`` of ``overrides``, in order (``scenario`` is
    changed in place and returned; not validated: call ``validate`` when all are set)."""
    for path, text in overrides:
        set_field(scenario, path, text)
    return scenario
