"""The one validator of user configs: pydantic, with its errors said as the project says them.

The system config (:mod:`sb3_wsis.system.config`, pydantic dataclasses) and the experiment
configs (:mod:`sb3_wsis.training.zoo`, ``TypedDict`` classes) declare their keys with the leaf
types below; :func:`first_problem` turns pydantic's :class:`~pydantic.ValidationError` into the
one :class:`Problem` a message is made of, naming the dotted key and what is allowed.

Two departures from pydantic's defaults, both kept from the hand-written checks this replaced:

- each leaf is strict (pydantic's lax mode would read ``"3"`` as 3 and ``true`` as 1), except
  that a whole float is an integer and an integer is a number (YAML writes ``1`` and ``1.0``
  alike), and a list is a tuple;
- the bounds of a value carry their own words (:class:`Allowed`), because pydantic's
  ``Input should be greater than 0`` names neither the interval nor its unit.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Iterator, Mapping
from typing import Annotated, Any, Literal, get_args, get_origin, get_type_hints

import annotated_types
from pydantic import BeforeValidator, ConfigDict, Strict, Tag, ValidationError
from pydantic_core import ErrorDetails
from typing_extensions import is_typeddict  # typing's misses typing_extensions.TypedDict on 3.11

from sb3_wsis.errors import UserError

#: The model config of every validated section: unknown keys and infinities are refused.
CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False)


def _integral(value: Any) -> Any:
    return int(value) if isinstance(value, float) and value.is_integer() else value


#: A number; an integer widens to a float, ``true`` is refused.
Number = Annotated[float, Strict()]
#: An integer; a whole float (``2.0``) narrows to an int, ``true`` is refused.
Integer = Annotated[int, BeforeValidator(_integral), Strict()]
#: ``true`` or ``false``, nothing else.
Flag = Annotated[bool, Strict()]
#: A string, nothing else.
Text = Annotated[str, Strict()]


@dataclasses.dataclass(frozen=True)
class Allowed(annotated_types.Interval):
    """Bounds pydantic applies (``gt``, ``ge``, ``lt``, ``le``) and the words a message says.

    ``Allowed(gt=0, lt=3, unit="kg/m^3")`` reads "in (0, 3) kg/m^3"; ``Allowed(ge=1,
    noun="an integer")`` reads "an integer >= 1".

    :param noun: words before the bounds.
    :param unit: words after them (a unit, or why).
    :param text: the whole words instead, for what bounds do not say (no bounds applied then
        unless given too).
    """

    noun: str = ""
    unit: str = ""
    text: str = ""

    def words(self) -> str:
        """What is allowed, as a message says it."""
        if self.text:
            return self.text
        low = f"[{self.ge}" if self.ge is not None else f"({self.gt}" if self.gt is not None else ""
        high = f"{self.le}]" if self.le is not None else f"{self.lt})" if self.lt is not None else ""
        if low and high:
            bounds = f"in {low}, {high}"
        elif low:
            bounds = (">= " if self.ge is not None else "> ") + low[1:]
        else:
            bounds = ("<= " if self.le is not None else "< ") + high[:-1]
        return " ".join(part for part in (self.noun, bounds, self.unit) if part)


#: pydantic error types of a value outside its bounds.
_RANGE = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}
#: What a :class:`Problem` is.
Kind = Literal["unknown", "type", "finite", "range", "refused"]


@dataclasses.dataclass(frozen=True)
class Problem:
    """The first thing wrong in a validated mapping.

    :param key: the dotted key (``battery.e_max``, ``policy_kwargs.n_critics``).
    :param kind: ``unknown`` (a key the mapping does not have), ``type`` (a value of the wrong
        type, or not one of the choices), ``finite`` (NaN or infinite), ``range`` (outside its
        bounds) or ``refused`` (a check of the section said why, :attr:`error`).
    :param value: the value as given that a message shows: the one at the level whose
        :class:`Allowed` gives the words (a whole list for "a list of keys"), else the one
        pydantic refused (an element of a list).
    :param annotation: the key's type, unions kept (what :func:`type_words` says).
    :param allowed: the innermost :class:`Allowed` on the way to the value, if any.
    :param names: for ``unknown``, the keys the mapping has.
    :param error: for ``refused``, the :class:`~sb3_wsis.errors.UserError` a check raised.
    """

    key: str
    kind: Kind
    value: Any
    annotation: Any = None
    allowed: Allowed | None = None
    names: tuple[str, ...] = ()
    error: UserError | None = None

    @property
    def held(self) -> Any:
        """The value as the key holds it (``2`` for a float key is ``2.0``, ``3.0`` for an integer
        key is ``3``): what a message about its range shows."""
        tp, value = _bare(self.annotation), self.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            return value
        if tp is float:
            return float(value)
        return int(value) if tp is int and float(value).is_integer() else value


def _unannotated(tp: Any) -> Any:
    while get_origin(tp) is Annotated:
        tp = get_args(tp)[0]
    return tp


def _optional(tp: Any) -> Any:
    """``X`` of ``X | None`` (``None`` for any other type)."""
    if get_origin(tp) in (types.UnionType, typing.Union):
        rest = [a for a in get_args(tp) if a is not type(None)]
        if len(rest) == 1 and len(get_args(tp)) == 2:
            return rest[0]
    return None


def _bare(tp: Any) -> Any:
    """``tp`` without ``Annotated`` and without ``| None``."""
    tp = _unannotated(tp)
    member = _optional(tp)
    return tp if member is None else _bare(member)


def _metadata(tp: Any) -> Iterator[Any]:
    while get_origin(tp) is Annotated:
        yield from tp.__metadata__
        tp = get_args(tp)[0]
    if _optional(tp) is not None:
        yield from _metadata(_optional(tp))  # the metadata of X in ``X | None``


def _keys(tp: Any) -> dict[str, Any] | None:
    """The keys of a section (a dataclass or a ``TypedDict``) and their types."""
    if (isinstance(tp, type) and dataclasses.is_dataclass(tp)) or is_typeddict(tp):
        return get_type_hints(tp, include_extras=True)
    return None


def type_words(tp: Any) -> str:
    """What a type allows, in words: ``a number or null``, ``one of 'rss', 'linear'``."""
    tp = _unannotated(tp)
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (types.UnionType, typing.Union):
        return " or ".join(type_words(a) for a in get_args(tp))
    if origin is tuple:
        return f"a list of {type_words(get_args(tp)[0])}"
    if tp is type(None):
        return "null"
    if _keys(tp) is not None:
        return "a mapping"
    words = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}
    return words.get(tp, getattr(tp, "__name__", str(tp)))


_ABSENT = object()


def _child(value: Any, step: str | int) -> Any:
    """``value[step]`` of a mapping or a list, :data:`_ABSENT` where there is none."""
    if isinstance(value, Mapping):
        return value.get(step, _ABSENT)
    if isinstance(value, list | tuple) and isinstance(step, int) and 0 <= step < len(value):
        return value[step]
    return _ABSENT


def _problem(error: ErrorDetails, root: Any, data: Any) -> Problem:
    """Where one pydantic error is: its location walked through the declared types and ``data``."""
    node, path, allowed, shown = root, list[str](), None, _ABSENT
    for step in error["loc"]:
        bare = _bare(node)
        keys = _keys(bare)
        if keys is not None:
            if step not in keys:
                return Problem(".".join([*path, str(step)]), "unknown", error["input"], names=tuple(keys))
            path.append(str(step))
            node, data = keys[str(step)], _child(data, step)
        elif isinstance(step, int) and get_origin(bare) in (tuple, list):
            args = get_args(bare)
            node = args[0] if len(args) == 2 and args[1] is Ellipsis else args[min(step, len(args) - 1)]
            data = _child(data, step)
        elif get_origin(bare) in (types.UnionType, typing.Union):
            # A discriminated union names the member it chose by its Tag (no step of the data).
            tagged = [a for a in get_args(bare) if any(m == Tag(str(step)) for m in _metadata(a))]
            if not tagged:
                break
            node = tagged[0]
        else:
            break
        found = next((m for m in _metadata(node) if isinstance(m, Allowed)), None)
        if found is not None:
            allowed, shown = found, data
    key, kind = ".".join(path), error["type"]
    value = error["input"] if shown is _ABSENT else shown
    cause = error.get("ctx", {}).get("error")
    if kind == "value_error" and isinstance(cause, UserError):
        return Problem(key, "refused", value, node, allowed, error=cause)
    verdict: Kind = "range" if kind in _RANGE else "finite" if kind == "finite_number" else "type"
    return Problem(key, verdict, value, node, allowed)


def _order(data: Any, prefix: str = "") -> list[str]:
    """The dotted keys of a nested mapping, in the order they were written."""
    out: list[str] = []
    if isinstance(data, Mapping):
        for key, value in data.items():
            dotted = f"{prefix}.{key}" if prefix else str(key)
            out += [dotted, *_order(value, dotted)]
    return out


def first_problem(error: ValidationError, root: Any, data: Mapping[str, Any]) -> Problem:
    """The problem a message reports when several keys are wrong.

    An unknown key or a wrong type comes before a value out of its bounds (the system config's
    hand-written checks went types first, then ranges), each in the order ``data`` gives its
    keys.

    :param error: what pydantic raised.
    :param root: the validated type (a pydantic dataclass or ``TypedDict``).
    :param data: the mapping as the user wrote it.
    """
    problems = [_problem(e, root, data) for e in error.errors()]
    order = _order(data)

    def rank(p: Problem) -> tuple[int, int]:
        written = [i for i, k in enumerate(order) if k == p.key or p.key.startswith(f"{k}.")]
        return (p.kind == "range", written[-1] if written else len(order))

    return min(problems, key=rank)
