"""What a result may be continued by (``--resume``), one rule for every command: the config it
was written with, less the keys that cannot change a number, key by key.

Left out of the comparison:

* :data:`OPERATIONAL` keys, at any depth (a sweep's inline base, its ``set``/``grid``/runs'
  dotted keys): ``executor`` (where the work runs never changes a result, bitwise, on any
  backend and worker count, so ``--resume -j 4`` continues a run started with 2),
  ``fem.checkpoint_every`` (how often the file is written: a resume redoes the rows since the
  last write to the same bits), a sweep's ``keep_results`` (whether the runs' own files are
  kept beside sweep.h5; sweep.h5 holds the same numbers either way) and the budgets, which
  bound how far a run goes, not what it computes (``max_macro_steps``: a run stopped at its
  budget, ``budget_reached``, resumes with a larger one). Nothing else is: a key that only
  names or labels a result (``name``) or advises (``scale``, whose warnings the file records)
  is part of what the file says, so it must still match.
* The input files a run reads, named by path (``revs``, ``ranking``: :data:`INPUTS`), when the
  result recorded their content hashes (``io/inputs.py`` checks those): the same bytes given as
  ``s.h5`` or ``/abs/s.h5``, or copied elsewhere, are the same input. A result written before
  hashes were recorded still compares the paths (nothing else says what it read).

A key the stored config does not hold at all, set now to its default, is no difference: a
later version's option, whose default computes what the version that wrote the file computed
(every new option is added so: the shipped results stay bitwise), so a run outlives an upgrade.

A refusal names the keys that differ (:func:`refusal`), dotted as ``--set`` takes them.
"""

from __future__ import annotations

import typing
from typing import Any

import yaml
from pydantic import BaseModel

OPERATIONAL = (("executor",), ("fem", "checkpoint_every"), ("keep_results",),
               ("max_macro_steps",))
INPUTS = ("revs", "ranking")
SHOWN = 4          # differing keys a refusal names (then "+N more")
VALUE_CHARS = 40   # of each value it shows


def _data(cfg: BaseModel | str) -> dict | None:
    """The config as plain data: a model, or the YAML text a result stores (None when that is
    no YAML mapping)."""
    if isinstance(cfg, BaseModel):
        return cfg.model_dump(mode="json")
    try:
        data = yaml.safe_load(cfg or "")
    except yaml.YAMLError:
        return None
    return data if isinstance(data, dict) else None


def _flat(x: Any, at: tuple = ()) -> dict[tuple, Any]:
    """{key path: value} of every leaf; a dotted mapping key (a sweep's ``set: {fem.ED: ..}``)
    splits like a nested one, a list holding mappings (a sweep's runs) by index."""
    if isinstance(x, dict) and x:
        out: dict[tuple, Any] = {}
        for k, v in x.items():
            out.update(_flat(v, at + (tuple(k.split(".")) if isinstance(k, str) else (k,))))
        return out
    if isinstance(x, list) and any(isinstance(v, dict) for v in x):
        out = {}
        for i, v in enumerate(x):
            out.update(_flat(v, at + (i,)))
        return out
    return {at: x}


def _operational(path: tuple) -> bool:
    n = len(path)
    return any(path[i:i + len(p)] == p for p in OPERATIONAL for i in range(n - len(p) + 1))


def compared(cfg: BaseModel | str, inputs_by_content: bool = False) -> dict[str, Any] | None:
    """{dotted key: value} of what a resume compares (see the module); None for a stored text
    that is no YAML mapping."""
    data = _data(cfg)
    if data is None:
        return None
    return {".".join(str(p) for p in k): v for k, v in _flat(data).items()
            if not _operational(k) and not (inputs_by_content and len(k) == 1 and k[0] in INPUTS)}


def _model_in(annotation) -> type | None:
    """The pydantic model class an annotation holds (itself, or inside Optional/Union)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _default_of(cfg: BaseModel, parts: list[str]) -> tuple[bool, Any]:
    """(True, the default in json mode) of the field at the key path ``parts`` of cfg's model;
    (False, None) where the path names no field with a default (a sweep's dotted sets, a
    list)."""
    cls: type | None = type(cfg)
    for i, part in enumerate(parts):
        field = getattr(cls, "model_fields", {}).get(part)
        if field is None:
            return False, None
        if i == len(parts) - 1:
            if field.is_required():
                return False, None
            default = field.get_default(call_default_factory=True)
            if isinstance(default, BaseModel):
                default = default.model_dump(mode="json")
            elif isinstance(default, tuple):
                default = list(default)
            return True, default
        cls = _model_in(field.annotation)
    return False, None


def _newer_at_default(cfg: BaseModel, dumped: dict, key: str, held: set) -> bool:
    """Whether the dotted ``key``, absent from a stored config whose key paths and their
    prefixes are ``held``, belongs to an option the stored config predates that ``cfg``
    (``dumped``: its json-mode dump) leaves at its default: the outermost part of its path the
    stored config lacks (an option, or a whole group of them) holds its default in cfg."""
    parts = key.split(".")
    j = next(j for j in range(1, len(parts) + 1) if tuple(parts[:j]) not in held)
    known, default = _default_of(cfg, parts[:j])
    if not known:
        return False
    value: Any = dumped
    for part in parts[:j]:
        value = value.get(part) if isinstance(value, dict) else None
    return default == value


def differences(stored: str, cfg: BaseModel, inputs_by_content: bool = False) -> list[str] | None:
    """The dotted keys whose values differ between a stored config (YAML text) and ``cfg``,
    sorted (a key the stored one lacks, at its default now, is none: the module); None when
    the stored text is no YAML mapping."""
    old, new = compared(stored, inputs_by_content), compared(cfg, inputs_by_content)
    if old is None:
        return None
    held = {tuple(k.split(".")[:j]) for k in old for j in range(1, k.count(".") + 2)}
    dumped = cfg.model_dump(mode="json")
    return sorted(k for k in old.keys() | new.keys()
                  if (k not in old and not _newer_at_default(cfg, dumped, k, held))
                  or k not in new or (k in old and old[k] != new[k]))


def _shown(data: dict, key: str) -> str:
    if key not in data:
        return "not set"
    text = repr(data[key])
    return text if len(text) <= VALUE_CHARS else text[:VALUE_CHARS - 1] + "…"


def refusal(stored: str, cfg: BaseModel, result, inputs_by_content: bool = False) -> str | None:
    """Why ``result`` (its stored config ``stored``) cannot be continued by ``cfg``, in one line
    naming the keys that differ and both values; None when it can."""
    keys = differences(stored, cfg, inputs_by_content)
    if keys == []:
        return None
    tail = "; cannot --resume it (pass --overwrite to start again)"
    if keys is None:
        return (f"{result}: was written with a different config (its stored config is "
                f"unreadable){tail}")
    old, new = compared(stored, inputs_by_content), compared(cfg, inputs_by_content)
    named = ", ".join(f"{k} ({_shown(old, k)} in the file, {_shown(new, k)} now)"
                      for k in keys[:SHOWN])
    more = f" (+{len(keys) - SHOWN} more)" if len(keys) > SHOWN else ""
    return f"{result}: was written with a different config: {named}{more}{tail}"


def resume_key(cfg: BaseModel | str, inputs_by_content: bool = False) -> str | None:
    """What a resume compares as one canonical text (equal texts: the result may be continued);
    None for a stored text that is no YAML mapping."""
    data = compared(cfg, inputs_by_content)
    return None if data is None else yaml.safe_dump(data, sort_keys=True)


def same_experiment(config_text: str, cfg: BaseModel, inputs_by_content: bool = False) -> bool:
    """Whether a stored config (YAML text) may be resumed by ``cfg``."""
    return differences(config_text, cfg, inputs_by_content) == []
