"""The TOML files experiments and sweeps are read from: presets, files, dotted keys, messages.

One reader for both kinds of file (:mod:`experiments.experiment`, :mod:`experiments.sweep`):
a preset by name from ``experiments/presets`` or a file by path, parsed into a plain dict
with the name it goes by unless it names itself (:func:`read_toml`; a file's stem made a name
by :func:`name_from_stem`); that name and the
description checked (:func:`name_and_description`); the shipped presets of each kind
(:func:`preset_names`); nested or dotted override tables flattened to ``{"a.b.c": value}``
(:func:`flatten`) and their keys checked (:func:`check_dotted`); and a value written as TOML
writes it, for error messages (:func:`show`, :func:`bad`).
"""

from __future__ import annotations

import os
import re
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

PRESETS = "experiments.presets"
"""The package holding the shipped presets, one ``<name>.toml`` each."""
KINDS: tuple[str, ...] = ("experiment", "sweep")
SWEEP_SUFFIX = "_sweep"
"""A preset whose name ends so is a sweep; every other preset is an experiment."""
ANY_KEY = "<key>"
"""In a pattern of :func:`check_dotted`, a part that any one key matches."""
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")
"""What a file's (or a condition's) name may be: letters, digits, '_' and '-', alnum first."""
_NOT_IN_NAME = re.compile(r"[^A-Za-z0-9_-]+")


# --------------------------------------------------------------------------------------------
# Error messages
# --------------------------------------------------------------------------------------------


def show(value: Any) -> str:
    """A value as it would be written in TOML (for error messages)."""
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, Mapping):
        if not value:
            return "{}"
        return "{ " + ", ".join(f"{k} = {show(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list | tuple):
        items = [show(v) for v in value[:6]] + (["..."] if len(value) > 6 else [])
        return "[" + ", ".join(items) + "]"
    return repr(value)


def bad(path: str, value: Any, allowed: str) -> ValueError:
    """``<path> = <value> is not allowed: expected <allowed>``, the value as TOML."""
    return ValueError(f"{path} = {show(value)} is not allowed: expected {allowed}")


# --------------------------------------------------------------------------------------------
# Presets and files
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TomlSource:
    """A parsed preset or file.

    Attributes
    ----------
    data : dict
        The file's tables, as ``tomllib`` reads them.
    name : str
        The name it goes by unless ``data`` names itself: the preset's name, or the file's
        stem made a name (:func:`name_from_stem`: ``my experiment.toml`` is ``my_experiment``).
    where : str
        ``preset <name>`` or the file's path, to lead error messages.
    folder : Path or None
        The file's folder, which relative paths in it are read from (None for a preset).
    """

    data: dict[str, Any]
    name: str
    where: str
    folder: Path | None


def preset_kind(name: str) -> str:
    """``"sweep"`` for a name ending in :data:`SWEEP_SUFFIX`, else ``"experiment"``."""
    return "sweep" if name.endswith(SWEEP_SUFFIX) else "experiment"


def preset_names(kind: str) -> tuple[str, ...]:
    """Names of the presets of one kind (``"experiment"`` or ``"sweep"``) shipped, sorted."""
    if kind not in KINDS:
        raise ValueError(f"unknown preset kind {kind!r}; kinds: {', '.join(KINDS)}")
    stems = (
        entry.name[: -len(".toml")]
        for entry in resources.files(PRESETS).iterdir()
        if entry.name.endswith(".toml")
    )
    return tuple(sorted(stem for stem in stems if preset_kind(stem) == kind))


def name_from_stem(stem: str) -> str:
    """The name a file without a ``name`` key goes by: its stem, made a :data:`NAME`.

    Each run of characters a name may not hold becomes one ``_``; then any ``_`` or ``-``
    at either end goes (``"my experiment (2)"`` → ``"my_experiment_2"``). ``""`` when no
    letter or digit is left. A name only labels outputs (the folder, ``scenario`` and
    ``run_id``), so a file name with a space is no reason to refuse the file.
    """
    return _NOT_IN_NAME.sub("_", stem).strip("_-")


def read_toml(source: str | os.PathLike, kind: str) -> TomlSource:
    """A preset of ``kind`` by name, or a TOML file by path, parsed.

    A string without a path separator or ``.toml`` suffix that names no file is a preset.

    Raises
    ------
    ValueError
        For an unknown preset, a missing or unreadable file, invalid TOML, or a file with no
        ``name`` key whose file name gives none; the message names the kind (``unknown sweep
        preset 'x'``, ``no experiment file at ...``).
    """
    text_source = os.fspath(source)
    is_file = os.sep in text_source or text_source.endswith(".toml") or Path(text_source).is_file()
    if not is_file:
        names = preset_names(kind)
        if text_source not in names:
            raise ValueError(
                f"unknown {kind} preset {text_source!r}; presets: "
                f"{', '.join(names)} (or give the path of a .toml file)"
            )
        entry = resources.files(PRESETS) / f"{text_source}.toml"
        text = entry.read_text(encoding="utf-8")
        name, where, folder = text_source, f"preset {text_source}", None
    else:
        path = Path(text_source)
        if not path.is_file():
            raise ValueError(f"no {kind} file at {path}")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as error:
            raise ValueError(f"cannot read {kind} file {path}: {error}") from None
        name, where, folder = name_from_stem(path.stem), str(path), path.parent
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{where} is not valid TOML: {error}") from None
    if not name and "name" not in data:
        raise ValueError(
            f"{where}: the file name {Path(where).stem!r} has no letter or digit to name the "
            f'{kind} by; add a name, e.g. name = "my_{kind}"'
        )
    return TomlSource(data, name, where, folder)


def name_and_description(data: Mapping[str, Any], name: str) -> tuple[str, str]:
    """A file's ``name`` (``name`` unless it has one) and ``description`` (``""``), checked.

    Raises
    ------
    ValueError
        For a name that is not :data:`NAME`'s or a description that is not a string.
    """
    name = data.get("name", name)
    if not isinstance(name, str) or not NAME.match(name):
        raise bad("name", name, "a name of letters, digits, '_' and '-' (starting alnum)")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise bad("description", description, "a string")
    return name, description


# --------------------------------------------------------------------------------------------
# Dotted keys
# --------------------------------------------------------------------------------------------


def flatten(
    table: Any,
    where: str,
    *,
    leaf: Callable[[tuple[str, ...], Mapping[str, Any]], bool],
    strict: bool = False,
) -> dict[str, Any]:
    """Nested or dotted keys → ``{"a.b.c": value}``, in the file's order.

    ``[grid.agents] count = ...``, ``agents.count = ...`` and ``"agents.count" = ...`` all
    read as the key ``agents.count``.

    Parameters
    ----------
    table : mapping
        The table to flatten.
    where : str
        Its key path, to lead error messages (``conditions.tom``, ``grid``, ``cells[2]``).
    leaf : callable
        ``leaf(key parts, table)``: whether a table met at that key path is a value itself
        (``agents.prior = { remembered = 6 }``) rather than more keys.
    strict : bool
        Whether an empty table that is not a value, or a key given twice (once dotted and
        once nested), is an error. Otherwise the empty table sets nothing and the last of
        the twice-given values wins.

    Raises
    ------
    ValueError
        For a table that is not one, a key that is not a string, and (``strict``) an empty
        table or a key given twice.
    """
    if not isinstance(table, Mapping):
        raise bad(where, table, "a table of dotted keys")
    flat: dict[str, Any] = {}

    def walk(prefix: tuple[str, ...], value: Any) -> None:
        if isinstance(value, Mapping) and not leaf(prefix, value):
            if not value and strict:
                raise ValueError(f"{where}.{'.'.join(prefix)} is an empty table")
            for key, inner in value.items():
                walk(prefix + _parts(key, where), inner)
            return
        key = ".".join(prefix)
        if strict and key in flat:
            raise ValueError(f"{where}: {key!r} is given twice")
        flat[key] = value

    for key, value in table.items():
        walk(_parts(key, where), value)
    return flat


def _parts(key: Any, where: str) -> tuple[str, ...]:
    if not isinstance(key, str):
        raise ValueError(f"{where}: keys must be strings, got {key!r}")
    return tuple(key.split("."))


def check_dotted(key: str, where: str, allowed: Sequence[str]) -> None:
    """Refuse a dotted key that matches none of the ``allowed`` patterns.

    A pattern is a dotted key whose parts match one for one; a part :data:`ANY_KEY`
    (``world.graph_params.<key>``) matches any key.

    Raises
    ------
    ValueError
        ``<where>: unknown key '<key>'; allowed keys: <the patterns>``.
    """
    parts = key.split(".")
    for pattern in allowed:
        expected = pattern.split(".")
        if len(expected) == len(parts) and all(
            e in (p, ANY_KEY) for e, p in zip(expected, parts, strict=True)
        ):
            return
    raise ValueError(f"{where}: unknown key {key!r}; allowed keys: {', '.join(allowed)}")


__all__ = [
    "KINDS",
    "NAME",
    "TomlSource",
    "bad",
    "check_dotted",
    "flatten",
    "name_and_description",
    "name_from_stem",
    "preset_kind",
    "preset_names",
    "read_toml",
    "show",
]
