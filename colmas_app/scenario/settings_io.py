"""Typed reading and writing of the settings dataclasses, driven by their type hints.

Every problem is collected (wrong type, value out of its options, unknown key with a did-you-mean), so
``colmas validate`` can report all of them at once.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal, get_args, get_origin, get_type_hints

from colmas_app.errors import Problem
from colmas_app.scenario.validation import number_problem, option_problem, suggest

__all__ = ["from_mapping", "to_mapping", "suggest"]


def _describe(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in get_args(tp))
    if tp is type(None):
        return "null"
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(tp, str(tp))


def _convert(value: Any, tp: Any, place: str, fieldname: str, problems: list[Problem]) -> tuple[bool, Any]:
    """(ok, converted value); appends a problem and returns (False, None) when ``value`` does not fit ``tp``."""
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        for arg in get_args(tp):
            trial: list[Problem] = []
            ok, out = _convert(value, arg, place, fieldname, trial)
            if ok:
                return True, out
        problems.append(Problem(place, fieldname, f"expected {_describe(tp)}, got {value!r}"))
        return False, None
    if tp is type(None):
        return (value is None), None
    if origin is Literal:
        bad = option_problem(value, get_args(tp), place, fieldname)
        if bad is None:
            return True, value
        problems.append(bad)
        return False, None
    if tp is float:
        bad = number_problem(value, place, fieldname)
        if bad is None:
            return True, float(value)
        if isinstance(value, int | float) and not isinstance(value, bool):
            problems.append(bad)
            return False, None
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return True, value
        if isinstance(value, float) and value.is_integer():
            return True, int(value)
    elif tp is str:
        if isinstance(value, str):
            return True, value
    elif tp is bool:
        if isinstance(value, bool):
            return True, value
    elif dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if isinstance(value, dict):
            return True, from_mapping(tp, value, f"{place}.{fieldname}" if fieldname else place, problems)
    else:
        return True, value
    problems.append(Problem(place, fieldname, f"expected {_describe(tp)}, got {value!r}"))
    return False, None


def from_mapping(cls: type, data: dict[str, Any], place: str, problems: list[Problem],
                 *, skip: tuple[str, ...] = ()) -> Any:
    """Build dataclass ``cls`` from ``data``; missing keys take their defaults, bad ones are reported."""
    hints = get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.name not in skip]
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key in skip:
            continue
        if key not in names:
            problems.append(Problem(place, key, f"unknown setting{suggest(key, names)}; known: {', '.join(names)}"))
            continue
        ok, out = _convert(value, hints[key], place, key, problems)
        if ok:
            kwargs[key] = out
    return cls(**kwargs)


def to_mapping(obj: Any, *, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """The inverse of :func:`from_mapping`: every field, nested dataclasses as dicts."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if f.name in skip:
            continue
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            value = to_mapping(value)
        out[f.name] = value
    return out
