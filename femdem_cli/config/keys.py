"""Dotted keys (``--set fem.explicit.damping=0.5``, a sweep's ``set``): which can exist in a
config model, and setting one into a config mapping.

* A key that cannot exist is an error before anything is set: an empty part
  (``fem..explicit``), a part that is no key of its model (``fem.explicit.dampin``), a part
  below a value that holds no keys (``fem.explicit.damping.sub``: a number).
* Mappings merge key by key: ``fem.explicit={damping: 0.5}`` sets ``damping`` and keeps the
  other explicit keys (replacing the block would silently reset them to their defaults).
* A mapping declared with :data:`DOTTED` (a sweep's ``set``, ``grid`` and each run's ``set``)
  is keyed by dotted keys of another model (the sweep's experiment): ``set.dem.IN=1e-3`` sets
  its one key ``dem.IN``, checked against that model. The model that owns such a mapping, or
  one above it, names the other model with a ``dotted_model(data)`` classmethod.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel


class BadKey(ValueError):
    """A dotted key that cannot exist, or cannot be set into the data it names."""


@dataclass(frozen=True)
class DottedKeys:
    """Marker (``Annotated[Dict[str, Any], DOTTED]``): a mapping of dotted keys of another
    model to values (``grid``: to lists of values)."""
    lists: bool = False


DOTTED = DottedKeys()
DOTTED_LISTS = DottedKeys(lists=True)


def split(key: str) -> list[str]:
    parts = key.split(".")
    if "" in parts:
        raise BadKey(f"{key}: a part of the key is empty (two dots in a row, or a dot at an "
                     "end)")
    return parts


# ------------------------------------------------------------------------------ the schema
@dataclass(frozen=True)
class _Node:
    kind: str            # model | dotted | free | list | scalar
    model: Any = None    # kind model: the model class
    item: Any = None     # kind list: the items' annotation
    marker: DottedKeys | None = None
    what: str = ""       # kind scalar: what it holds, for messages


def _what(ann: Any) -> str:
    if typing.get_origin(ann) is typing.Literal:
        return "one of " + ", ".join(str(a) for a in typing.get_args(ann))
    if ann is bool:
        return "a boolean"
    if ann in (int, float):
        return "a number"
    if ann is str:
        return "text"
    if isinstance(ann, type) and issubclass(ann, Path):
        return "a path"
    return "a value"


def _node(ann: Any, metadata=()) -> _Node:
    marker = next((m for m in metadata if isinstance(m, DottedKeys)), None)
    origin = typing.get_origin(ann)
    if origin is typing.Annotated:
        args = typing.get_args(ann)
        return _node(args[0], tuple(metadata) + tuple(args[1:]))
    if marker is not None:
        return _Node("dotted", marker=marker)
    if origin in (typing.Union, types.UnionType):
        arms = [_node(a) for a in typing.get_args(ann) if a is not type(None)]
        for kind in ("model", "dotted", "free", "list"):   # the arm a key can descend into
            arm = next((a for a in arms if a.kind == kind), None)
            if arm is not None:
                return arm
        return _Node("scalar", what=" or ".join(a.what for a in arms))
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return _Node("model", model=ann)
    if ann is Any or ann is dict or origin in (dict, typing.Dict) or ann is typing.Dict:
        return _Node("free")
    if ann in (list, tuple) or origin in (list, tuple):
        args = typing.get_args(ann)
        return _Node("list", item=args[0] if args else Any)
    return _Node("scalar", what=_what(ann))


def _field(model: type[BaseModel], name: str) -> _Node:
    f = model.model_fields[name]
    return _node(f.annotation, tuple(f.metadata))


def resolve(model: type[BaseModel], key: str, value: Any = None, data: Any = None) -> list:
    """Check that ``key`` (with ``value``, when it is a mapping) can exist in ``model``; return
    where it goes: the path of keys (list indices as ints) into the config mapping, a
    :data:`DOTTED` mapping's dotted key as one part. ``data``: the config mapping so far (it
    tells which model a dotted key is of). Raises :class:`BadKey`."""
    parts = split(key)
    node, owners, where = _Node("model", model=model), [], []
    cur = data
    for i, part in enumerate(parts):
        done = ".".join(parts[:i])
        if node.kind == "model":
            if isinstance(cur, dict) and hasattr(node.model, "dotted_model"):
                owners.append((node.model, cur))
            if part not in node.model.model_fields:
                raise BadKey(f"{done + '.' if done else ''}{part}: unknown key")
            node = _field(node.model, part)
            where.append(part)
        elif node.kind == "list":
            if not part.isdigit():
                raise BadKey(f"{key}: cannot exist: {done} is a list; give an item's index "
                             f"({done}.0), not {part!r}")
            node = _node(node.item)
            where.append(int(part))
        elif node.kind == "dotted":
            rest = ".".join(parts[i:])
            _check_dotted(owners, rest, value, node.marker, f"{done}.")
            return where + [rest]
        elif node.kind == "free":
            return where + parts[i:]
        else:
            raise BadKey(f"{key}: cannot exist: {done} is {node.what}, it holds no keys")
        cur = _child(cur, where[-1])
    _check_value(node, value, key, owners)
    return where


def _child(cur: Any, part) -> Any:
    if isinstance(cur, dict):
        return cur.get(part)
    if isinstance(cur, list) and isinstance(part, int) and part < len(cur):
        return cur[part]
    return None


def _target(owners: list) -> type[BaseModel] | None:
    """The model a :data:`DOTTED` mapping's keys are of (None: not known yet, e.g. the sweep
    names no valid experiment; its own validation says so)."""
    for model, data in reversed(owners):
        target = model.dotted_model(data)
        if target is not None:
            return target
    return None


def _check_dotted(owners: list, key: str, value: Any, marker: DottedKeys, prefix: str) -> None:
    target = _target(owners)
    if target is None:
        return
    try:
        values = value if marker.lists and isinstance(value, list) else [value]
        for v in values:
            resolve(target, key, v)
    except BadKey as exc:
        raise BadKey(f"{prefix}{exc}") from None


def _check_value(node: _Node, value: Any, key: str, owners: list) -> None:
    """The keys of a mapping ``value`` set at ``key``: each must exist where it lands."""
    if not isinstance(value, dict):
        return
    if node.kind == "model":
        if hasattr(node.model, "dotted_model"):
            owners = owners + [(node.model, value)]
        for k, v in value.items():
            if not isinstance(k, str) or k not in node.model.model_fields:
                raise BadKey(f"{key}.{k}: unknown key")
            _check_value(_field(node.model, k), v, f"{key}.{k}", owners)
    elif node.kind == "dotted":
        for k, v in value.items():
            _check_dotted(owners, str(k), v, node.marker, f"{key}.")
    elif node.kind == "scalar" and value:
        k = next(iter(value))
        raise BadKey(f"{key}.{k}: cannot exist: {key} is {node.what}, it holds no keys")


# ------------------------------------------------------------------------------ the data
def merge(dst: dict, src: dict) -> None:
    """``src`` into ``dst``, mappings key by key (at every depth), anything else replaced."""
    for k, v in src.items():
        if isinstance(v, dict) and isinstance(dst.get(k), dict):
            merge(dst[k], v)
        else:
            dst[k] = _copy(v)


def _copy(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_copy(x) for x in v]
    return v


def assign(data: dict, path: list, value: Any) -> None:
    """Set ``value`` at ``path`` (from :func:`resolve`, or a dotted key split at its dots)
    into ``data``, a mapping value merged into a mapping there. A missing or null mapping on
    the way is made; a value that holds no keys on the way is an error (:class:`BadKey`)."""
    cur: Any = data
    for i, part in enumerate(path[:-1]):
        done = ".".join(str(p) for p in path[:i + 1])
        if isinstance(cur, list):
            if not (isinstance(part, int) and part < len(cur)):
                raise BadKey(f"{done}: no such item (the list has {len(cur)})")
            nxt = cur[part]
        else:
            nxt = cur.get(part)
        if nxt is None:
            nxt = {}
            cur[part] = nxt
        elif not isinstance(nxt, (dict, list)):
            raise BadKey(f"{'.'.join(str(p) for p in path)}: cannot exist: {done} is "
                         f"{nxt!r}, not a mapping")
        cur = nxt
    last = path[-1]
    if isinstance(cur, list):
        if not (isinstance(last, int) and last < len(cur)):
            raise BadKey(f"{'.'.join(str(p) for p in path)}: no such item (the list has "
                         f"{len(cur)})")
    if isinstance(value, dict) and isinstance(cur[last] if isinstance(cur, list)
                                              else cur.get(last), dict):
        merge(cur[last], value)
    else:
        cur[last] = _copy(value)


def leaves(key: str, value: Any) -> list[str]:
    """The dotted keys an override writes: ``key`` itself, or each leaf of a mapping value."""
    if isinstance(value, dict) and value:
        return [leaf for k, v in value.items() for leaf in leaves(f"{key}.{k}", v)]
    return [key]
