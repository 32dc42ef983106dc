"""``[expect]`` keys checked against a summary model, without running anything.

A key is a dotted path into summary.json (``filters.SHIP_FIJI.ekf.pos_rms_m``). Walked through
the model's fields, each segment names a field, except under a ``dict[str, X]`` (station ids,
filter, chain and model names), which takes one segment of any name; the path must end on a
number (an ``int`` or ``float`` field, nullable or not). A dict whose key type is marked
:class:`~.base.KeyOf` (``StationKey``, ``FilterKey``, ``ChainKey``, ``ModelKey``) takes only the
names the scenario declares for that domain (``ScenarioFile.expect_names``: ``SHIP_FJI`` for
``SHIP_FIJI`` is refused here, not found after a whole run); other names (real-time chains,
pointing sources) are checked when the run's summary is (``--check``).

The messages are those of the run-time check (:mod:`ops_replay.pipeline.expect`), so a typo
reads the same whether ``validate`` or ``run --check`` finds it.
"""

from __future__ import annotations

import types
from collections.abc import Iterable, Mapping
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel

from ...errors import ScenarioError
from .base import KeyOf

__all__ = ["check_expect_keys", "figure_type", "require_expect_keys"]

_NUMBERS = (int, float)


class _NoKey(LookupError):
    """The path names no key of the summary at ``segment``."""

    def __init__(self, segment: str) -> None:
        super().__init__(segment)
        self.segment = segment


class _NotNamed(LookupError):
    """The path's ``segment`` under a :class:`KeyOf` dict is not a name of its ``domain``."""

    def __init__(self, segment: str, domain: str, allowed: frozenset[str]) -> None:
        super().__init__(segment)
        self.segment, self.domain, self.allowed = segment, domain, allowed


def _domain(key_type: Any) -> str | None:
    """The :class:`KeyOf` domain of a dict's key type, if it is marked."""
    if get_origin(key_type) is Annotated:
        for meta in key_type.__metadata__:
            if isinstance(meta, KeyOf):
                return meta.domain
    return None


Names = Mapping[str, frozenset[str]]


def _strip_none(tp: Any) -> Any:
    """``X | None`` as ``X`` (a nullable figure or an optional section is walked into);
    other unions are left as they are."""
    if get_origin(tp) in (Union, types.UnionType):
        rest = [a for a in get_args(tp) if a is not type(None)]
        if len(rest) == 1:
            return rest[0]
    return tp


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def figure_type(model_type: type[BaseModel], key: str, names: Names | None = None) -> Any:
    """The type that the dotted ``key`` names in ``model_type`` (``None`` stripped), or
    :class:`_NoKey` naming the first segment that is not there (:class:`_NotNamed` for one
    that is not among ``names`` of its dict's domain, when ``names`` has that domain)."""
    tp: Any = model_type
    for segment in key.split("."):
        tp = _strip_none(tp)
        if _is_model(tp):
            field = tp.model_fields.get(segment)
            if field is None:
                raise _NoKey(segment)
            tp = field.annotation
        elif get_origin(tp) is dict:
            key_type, tp = get_args(tp)
            domain = _domain(key_type)
            allowed = (names or {}).get(domain) if domain else None
            if allowed and segment not in allowed:
                raise _NotNamed(segment, domain, allowed)
        else:
            raise _NoKey(segment)
    return _strip_none(tp)


def _json_kind(tp: Any) -> str:
    """What a value of type ``tp`` is in the summary, named as the run-time check names it."""
    if _is_model(tp) or get_origin(tp) is dict:
        return "dict"
    if get_origin(tp) is list:
        return "list"
    if get_origin(tp) in (Union, types.UnionType):
        return " | ".join(_json_kind(a) for a in get_args(tp) if a is not type(None))
    return getattr(tp, "__name__", str(tp))


def check_expect_keys(
    model_type: type[BaseModel],
    bounds_keys: Iterable[str],
    source: str,
    table: str = "expect",
    names: Names | None = None,
) -> list[str]:
    """One message per key of ``bounds_keys`` that does not name a numeric figure of
    ``model_type`` (or names a station, filter … the scenario does not declare, by ``names``),
    in the house style (``<source>: <table>.<key>: expected …``); ``[]`` when every key does."""
    problems = []
    for key in bounds_keys:
        try:
            tp = figure_type(model_type, key, names)
        except _NotNamed as bad:
            problems.append(
                f"{source}: {table}.{key}: expected a {bad.domain} of the scenario, one of "
                f"{', '.join(sorted(bad.allowed))} (got {bad.segment!r})"
            )
            continue
        except _NoKey as missing:
            problems.append(
                f"{source}: {table}.{key}: expected a figure of the summary "
                f"(no key {missing.segment!r} there)"
            )
            continue
        if tp not in _NUMBERS:
            problems.append(
                f"{source}: {table}.{key}: expected a numeric figure of the summary "
                f"(it is {_json_kind(tp)})"
            )
    return problems


def require_expect_keys(
    model_type: type[BaseModel],
    bounds_keys: Iterable[str],
    source: str,
    table: str = "expect",
    names: Names | None = None,
) -> None:
    """:func:`check_expect_keys`, raising a :class:`ScenarioError` (exit 2) that names every
    bad key."""
    problems = check_expect_keys(model_type, bounds_keys, source, table, names)
    if problems:
        raise ScenarioError("; ".join(problems))
