"""The one rule that keeps sprocket_set, the teeth and the links in step
(chain_model_py.parameters.resolved_values), over random change sets.

The oracle is the invariant the parameters must keep, written here from
the rule's statement: after any accepted change, a named set's row is what
the teeth and links say; a change that names a set gets that set; a change
of teeth alone gets those teeth; everything else is as sent."""

from __future__ import annotations

from typing import Any

from chain_model_py.sprockets import SET_KEYS, resolved_values
from hypothesis import given
from hypothesis import strategies as st

from chain_model_py import ChainParams, ParameterError

NAMES = ("16-40", "15-36", "20-20", "a", "b")
teeth = st.integers(min_value=8, max_value=60)
links = st.integers(min_value=100, max_value=200)


@st.composite
def tables(draw: st.DrawFn) -> dict[str, Any]:
    names = draw(st.lists(st.sampled_from(NAMES), min_size=1, max_size=4, unique=True))
    n = len(names)
    return {
        "sprocket_sets.names": names,
        "sprocket_sets.driving_teeth": draw(st.lists(teeth, min_size=n, max_size=n)),
        "sprocket_sets.driven_teeth": draw(st.lists(teeth, min_size=n, max_size=n)),
        "sprocket_sets.chain_links": draw(st.lists(links, min_size=n, max_size=n)),
    }


@st.composite
def consistent(draw: st.DrawFn) -> dict[str, Any]:
    """A value set that keeps the invariant: a set is chosen from the table,
    or custom teeth are given."""
    values = draw(tables())
    if draw(st.booleans()):
        i = draw(st.integers(0, len(values["sprocket_sets.names"]) - 1))
        values["sprocket_set"] = values["sprocket_sets.names"][i]
        for key in SET_KEYS:
            values[key] = values[f"sprocket_sets.{key}"][i]
    else:
        values["sprocket_set"] = ""
        values.update({"driving_teeth": draw(teeth), "driven_teeth": draw(teeth), "chain_links": draw(links)})
    values["pitch"] = 0.015875
    return values


@st.composite
def changes(draw: st.DrawFn) -> dict[str, Any]:
    change: dict[str, Any] = {}
    if draw(st.booleans()):
        change["sprocket_set"] = draw(st.sampled_from(("", *NAMES, "missing")))
    for key in SET_KEYS:
        if draw(st.booleans()):
            change[key] = draw(links if key == "chain_links" else teeth)
    if draw(st.booleans()):
        change.update(draw(tables()))
    if draw(st.booleans()):
        change["pitch"] = 0.0127
    return change


def row(values: dict[str, Any], name: str) -> tuple[int, int, int]:
    i = list(values["sprocket_sets.names"]).index(name)
    return tuple(values[f"sprocket_sets.{k}"][i] for k in SET_KEYS)


@given(consistent(), changes())
def test_the_parameters_always_say_what_the_model_runs(current: dict[str, Any], change: dict[str, Any]) -> None:
    try:
        result = resolved_values(current, change)
    except ParameterError:
        return
    teeth_of = tuple(result[k] for k in SET_KEYS)
    if result["sprocket_set"]:
        assert teeth_of == row(result, result["sprocket_set"])
    if "sprocket_set" in change:
        assert result["sprocket_set"] == change["sprocket_set"]
    named_teeth = {k: v for k, v in change.items() if k in SET_KEYS}
    if "sprocket_set" not in change and any(v != current[k] for k, v in named_teeth.items()):
        assert result["sprocket_set"] == ""
    for key, value in named_teeth.items():
        assert result[key] == value
    for key, value in {**current, **change}.items():
        if key not in (*SET_KEYS, "sprocket_set"):
            assert result[key] == value


@given(consistent(), changes())
def test_a_refused_change_is_one_that_cannot_keep_the_invariant(
    current: dict[str, Any], change: dict[str, Any]
) -> None:
    try:
        resolved_values(current, change)
    except ParameterError as exc:
        merged = {**current, **change}
        name = change.get(
            "sprocket_set",
            "" if any(change.get(k, current[k]) != current[k] for k in SET_KEYS) else current["sprocket_set"],
        )
        assert name, "custom sprockets never contradict anything"
        in_table = name in merged["sprocket_sets.names"]
        assert not in_table or any(
            change[k] != v for k, v in zip(SET_KEYS, row(merged, name), strict=True) if k in change
        ), exc


@given(consistent(), changes())
def test_resolving_twice_changes_nothing(current: dict[str, Any], change: dict[str, Any]) -> None:
    try:
        once = resolved_values(current, change)
    except ParameterError:
        return
    assert resolved_values(once, {}) == once
    assert resolved_values(once, once) == once


def test_with_values_and_the_node_use_the_same_rule() -> None:
    base = ChainParams.defaults()
    edited = base.with_values({"sprocket_sets.driving_teeth": [17, 15, 20, 16, 16, 18, 18]})
    assert (edited.sprocket_set, edited.driving_teeth) == ("16-40", 17)
    names = [s.name for s in base.sprocket_sets]
    both = base.with_values({"sprocket_set": "15-36", "sprocket_sets.names": names})
    assert (both.driving_teeth, both.driven_teeth, both.chain_links) == (15, 36, 118)
