"""Named sprocket sets and the one rule that keeps ``sprocket_set``, the
teeth and the links in step."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .messages import brief
from .specs import PARAMETER_SPECS, ParameterError

SET_KEYS = ("driving_teeth", "driven_teeth", "chain_links")
"""The parameters a named sprocket set decides."""


@dataclass(frozen=True)
class SprocketSet:
    name: str
    driving_teeth: int
    driven_teeth: int
    chain_links: int


def sprocket_sets_from(values: Mapping[str, Any], source: str | None = None) -> tuple[SprocketSet, ...]:
    """The sets of the ``sprocket_sets.*`` table in ``values``, checked:
    types and ranges, one entry per name in every column, unique non-empty
    names.  Raises ParameterError naming the column."""
    names = PARAMETER_SPECS["sprocket_sets.names"].check(values["sprocket_sets.names"], source)
    assert isinstance(names, tuple)
    columns: list[tuple[int, ...]] = []
    for key in SET_KEYS:
        name = f"sprocket_sets.{key}"
        column = PARAMETER_SPECS[name].check(values[name], source)
        assert isinstance(column, tuple)
        if len(column) != len(names):
            raise ParameterError(name, f"has {len(column)} entries but sprocket_sets.names has {len(names)}", source)
        columns.append(column)  # type: ignore[arg-type]
    if len(set(names)) != len(names):
        raise ParameterError("sprocket_sets.names", "names must be unique", source)
    if any(not n for n in names):
        raise ParameterError("sprocket_sets.names", "names must not be empty", source)
    return tuple(SprocketSet(str(n), a, b, c) for n, a, b, c in zip(names, *columns, strict=True))


def resolved_values(
    current: Mapping[str, Any], changes: Mapping[str, Any], source: str | None = None
) -> dict[str, Any]:
    """All values after ``changes`` to the consistent set ``current``, with
    ``sprocket_set`` and SET_KEYS made to agree, so that the parameters say
    what the model runs.  The one rule, for files, start-up and runtime:

    1. A change naming a set takes its teeth and links from the (possibly
       also changed) ``sprocket_sets.*`` table; teeth or links in the same
       change must agree with it.  ``sprocket_set: ''`` keeps them as given.
    2. A change of teeth or links to a new value that names no set leaves
       the set: ``sprocket_set`` becomes ``''`` (custom sprockets).
    3. Otherwise the active set stays, and an edit of its row in the table
       carries over to the teeth and links.

    Other values pass through unchecked.  Raises ParameterError when the
    named set does not exist or the change contradicts it.
    """
    values = {**current, **changes}
    explicit = {key: changes[key] for key in SET_KEYS if key in changes}
    if "sprocket_set" in changes:
        name = changes["sprocket_set"]
    elif any(value != current.get(key) for key, value in explicit.items()):
        name = ""
    else:
        name = current.get("sprocket_set", "")
    name = PARAMETER_SPECS["sprocket_set"].check(name, source)
    values["sprocket_set"] = name
    if not name:
        return values
    sets = sprocket_sets_from(values, source)
    match = next((s for s in sets if s.name == name), None)
    if match is None:
        # Every name, not a brief: the list is what the user picks the right one from.
        known = ", ".join(repr(s.name) for s in sets) if sets else "none"
        raise ParameterError("sprocket_set", f"no set named {brief(name)} (known: {known})", source)
    for key, value in explicit.items():
        if value != getattr(match, key):
            raise ParameterError(
                key,
                f"{brief(value)} contradicts sprocket_set {brief(name)} ({getattr(match, key)}); "
                "set sprocket_set to '' for custom sprockets",
                source,
            )
    values.update({key: getattr(match, key) for key in SET_KEYS})
    return values
