"""YAML loading with line numbers, `--set` overrides and one-line validation errors.

Every config error reads ``FILE:LINE: dotted.key: what is wrong`` so a user can jump to it;
an override from the shell reads ``--set dotted.key=value: what is wrong``.
"""

from __future__ import annotations

import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo, field_validator

from femdem_cli.config import keys
from femdem_cli.config.resume import resume_key, same_experiment  # noqa: F401 (one rule: there)
from femdem_cli.errors import InputError


def _bool_misplaced(ann: Any, value: Any) -> bool:
    """True when ``value`` holds a boolean where ``ann`` (a field's type) wants no boolean.

    YAML reads ``yes``/``true`` as booleans and pydantic would take them as 1 for a number,
    so ``count: yes`` would silently mean one REV.
    """
    origin = typing.get_origin(ann)
    if origin is typing.Annotated:
        return _bool_misplaced(typing.get_args(ann)[0], value)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(ann)
        if isinstance(value, bool):
            return not any(a is bool or a is Any for a in args)
        return any(_bool_misplaced(a, value) for a in args if a is not type(None))
    if isinstance(value, bool):
        return ann is not bool and ann is not Any and origin is not typing.Literal
    if origin in (list, tuple) and isinstance(value, (list, tuple)):
        args = typing.get_args(ann) or (Any,)
        return any(_bool_misplaced(args[0], v) for v in value)
    return False


class StrictModel(BaseModel):
    """Base of every config model: unknown keys are errors, values are checked on assignment,
    every float is finite and a boolean is never taken for a number."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_numbers(cls, value: Any, info: ValidationInfo) -> Any:
        field = cls.model_fields.get(info.field_name) if info.field_name else None
        if field is not None and _bool_misplaced(field.annotation, value):
            raise ValueError(f"a boolean ({value!r}) is not accepted here; give a number")
        return value


M = TypeVar("M", bound=BaseModel)


def _line_map(node: yaml.Node, source: str, prefix: tuple = (), out: dict | None = None) -> dict:
    """Map every dotted key path of a composed YAML tree to its 1-based line number.

    A key given twice in one mapping is an error naming both lines (YAML would silently keep
    the last one, so a pasted block could override a value without anyone noticing).
    """
    out = {} if out is None else out
    if isinstance(node, yaml.MappingNode):
        seen: dict = {}
        for k, v in node.value:
            path = prefix + (k.value,)
            line = k.start_mark.line + 1
            if isinstance(k.value, str) and k.value in seen:
                key = ".".join(str(p) for p in path)
                raise InputError(f"{source}:{line}: {key}: duplicate key (first given at line "
                                 f"{seen[k.value]})")
            if isinstance(k.value, str):
                seen[k.value] = line
            out[path] = line
            _line_map(v, source, path, out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            path = prefix + (i,)
            out[path] = v.start_mark.line + 1
            _line_map(v, source, path, out)
    return out


# YAML aliases may repeat a value, and an alias of a list of aliases repeats it again: a
# 283-byte "alias bomb" expands to billions of values (1.2 GB in the line map before this
# bound). Aliases may add at most this many values to a document beyond those written out.
MAX_ALIAS_EXPANSION = 100_000


def _expansion(root: yaml.Node) -> tuple[int, int]:
    """(values the document holds with its aliases expanded, distinct values written),
    counted without expanding anything (each node's size once, by identity)."""
    memo: dict[int, int] = {}

    def size(n: yaml.Node) -> int:
        k = id(n)
        if k in memo:
            return memo[k]
        memo[k] = 1  # a node that holds itself (an anchor inside its own value) counts once
        total = 1
        if isinstance(n, yaml.MappingNode):
            total += sum(size(a) + size(b) for a, b in n.value)
        elif isinstance(n, yaml.SequenceNode):
            total += sum(size(v) for v in n.value)
        memo[k] = total
        return total

    total = size(root)
    return total, len(memo)


def set_dotted(data: dict, key: str, value: Any) -> None:
    """Set a dotted key into a config mapping, a mapping value merged key by key
    (:func:`femdem_cli.config.keys.assign`; raises :class:`~femdem_cli.config.keys.BadKey`)."""
    keys.assign(data, keys.split(key), value)


def parse_overrides(overrides: list[str]) -> list[tuple[str, Any]]:
    """Parse ``dotted.key=value`` strings; the value is YAML (so ``[a, b]`` is a list)."""
    parsed = []
    for item in overrides:
        if "=" not in item:
            raise InputError(f"--set {item}: expected dotted.key=value")
        key, text = item.split("=", 1)
        key = key.strip()
        if not key:
            raise InputError(f"--set {item}: empty key")
        try:
            node = yaml.compose(text, Loader=yaml.SafeLoader)
            if node is not None:
                total, written = _expansion(node)
                if total - written > MAX_ALIAS_EXPANSION:
                    raise InputError(f"--set {key}=...: its YAML aliases expand to {total:.3g} "
                                     f"values, more than {MAX_ALIAS_EXPANSION} added by aliases")
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise InputError(f"--set {item}: value is not valid YAML ({exc.__class__.__name__})")
        except RecursionError:
            raise InputError(f"--set {key}=...: the value is nested too deeply to read") from None
        parsed.append((key, value))
    return parsed


def read_yaml(path: Path) -> tuple[dict, dict]:
    """Read a YAML mapping safely; return (data, line map). Raises InputError on any problem."""
    path = Path(path)
    from femdem_cli.io.inputs import check_input_file

    check_input_file(path, "a config file")  # reading a FIFO waits for a writer for ever
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"{path}: config file not found")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read config ({exc})")
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        if node is not None:
            total, written = _expansion(node)
            if total - written > MAX_ALIAS_EXPANSION:
                raise InputError(f"{path}: its YAML aliases expand to {total:.3g} values from "
                                 f"{written} written, more than {MAX_ALIAS_EXPANSION} added by "
                                 "aliases (an alias bomb?); write the values out")
        data = yaml.safe_load(text)
        lines = _line_map(node, str(path)) if node is not None else {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f":{mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"{path}{where}: invalid YAML: {problem}")
    except RecursionError:
        raise InputError(f"{path}: its YAML is nested too deeply to read") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"{path}:1: the config must be a mapping of keys to values")
    return data, lines


def _error_line(loc: tuple, lines: dict) -> int | None:
    loc = tuple(loc)
    while loc:
        if loc in lines:
            return lines[loc]
        loc = loc[:-1]
    return None


def validate(model: type[M], data: dict, source: str, lines: dict | None = None,
             overridden: dict | None = None, override_source: str = "--set") -> M:
    """Validate ``data`` against ``model``; report the first errors as ``source:line: key: msg``
    (``override_source key=value: key: msg`` for a key that came from ``overridden``)."""
    lines = lines or {}
    overridden = overridden or {}
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        msgs = []
        for err in exc.errors():
            loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
            key = ".".join(str(p) for p in loc) or "<root>"
            msg = "unknown key" if err["type"] == "extra_forbidden" else err["msg"]
            msg = msg.removeprefix("Value error, ")  # pydantic's wrapper says nothing to a user
            over = next((k for k in overridden
                         if any(key == leaf or key.startswith(leaf + ".")
                                for leaf in keys.leaves(k, overridden[k]))), None)
            if over is not None:
                msgs.append(f"{override_source} {over}={overridden[over]!r}: {key}: {msg}")
            else:
                line = _error_line(loc, lines)
                where = f"{source}:{line}" if line else source
                msgs.append(f"{where}: {key}: {msg}")
        raise InputError("; ".join(msgs[:3]) + (f" (+{len(msgs) - 3} more)" if len(msgs) > 3 else ""))


def load_config(path: Path | str, model: type[M], overrides: list[str] | None = None) -> M:
    """Load, override and validate a YAML config file.

    Each override is checked against ``model`` before it is set: a key that cannot exist is
    an error naming the ``--set`` (:mod:`femdem_cli.config.keys`); a mapping value merges key
    by key. A mapping the model declares keyed by dotted keys (a sweep's ``set``, ``grid``,
    each run's ``set``: ``keys.DOTTED``) takes the rest of the key as one key:
    ``set.dem.IN=1e-3`` sets the key ``dem.IN`` of ``set``."""
    path = Path(path)
    data, lines = read_yaml(path)
    if not data:
        # an empty file would silently start the full default job (hours at paper size)
        example = next(iter(model.model_fields), "key")
        raise InputError(f"{path}: the config is empty; give at least one key of "
                         f"{model.__name__} (e.g. `{example}: ...`), even one that repeats a "
                         "default, to run the defaults on purpose")
    overridden = {}
    for key, value in parse_overrides(overrides or []):
        try:
            keys.assign(data, keys.resolve(model, key, value, data), value)
        except keys.BadKey as exc:
            raise InputError(f"--set {key}={value!r}: {exc}") from None
        overridden[key] = value
    return validate(model, data, str(path), lines, overridden)


def dump_config(cfg: BaseModel) -> str:
    """The resolved config as YAML text (stored in every result file and shown by show-config)."""
    return yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)
