"""The sweep's folder: ``sweep.json`` (its identity), ``parts/``, the lock, the log, provenance.

``DIR/sweep.json`` is the sweep's identity: the resolved sweep (every cell × condition's
resolved experiment and the seeds), not how it is run. A rerun of the same sweep skips the
parts already written; a different sweep into the same folder is refused, naming the first
difference. ``provenance.json`` adds versions, the command line and times, and per cell its
overrides, resolved conditions and world (``cells.<cell>.world.edges``). ``log.jsonl`` gets
one line per event (start, each task with its host and times, end).
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from experiments import UsageError
from experiments.experiment import ResolvedExperiment
from experiments.sweep.spec import Sweep, Task
from experiments.sweep.values import json_default, plain_json

PARTS = "parts"
SWEEP_JSON = "sweep.json"
LOG = "log.jsonl"
NOT_COMPARED = ("sweep", "description")  # sweep.json keys a rerun may change


def part_path(out: Path, task: Task) -> Path:
    """``out/parts/<cell>-<condition>-seed<seed>.parquet``."""
    return out / PARTS / f"{task.name}.parquet"


def prepare_folder(
    sweep: Sweep, out: str | os.PathLike, *, create: bool = True, force: bool = False
) -> Path:
    """Check ``out`` and make it this sweep's folder (``sweep.json``, ``parts/``).

    A folder holding this sweep already is resumed; one holding another sweep is refused,
    as is one with parts but no readable ``sweep.json`` object (parts are never adopted by a
    sweep they cannot be matched to), and so is one holding anything but an earlier sweep's
    outputs unless ``force``
    (``--force``: the sweep's files are added beside the others, which are kept). With
    ``create=False`` only the checks run.

    Raises
    ------
    experiments.UsageError
        Naming the folder and what is wrong, before any task runs.
    """
    from experiments.outputs import check_output_dir

    folder = check_output_dir(out, force=force, command="sweep")
    identity = sweep.identity()
    marker = folder / SWEEP_JSON
    if os.path.lexists(marker):
        _check_identity(marker, identity, out)
    elif (folder / PARTS).is_dir() and any((folder / PARTS).iterdir()):
        raise UsageError(
            f"--out: {out} holds parts but no {SWEEP_JSON}, so they cannot be matched to "
            "this sweep; give another --out"
        )
    if create:
        (folder / PARTS).mkdir(parents=True, exist_ok=True)
        if not os.path.lexists(marker):
            _create_once(identity, marker)
            # another sweep may have made it between the check above and here: the one on
            # disk is the folder's identity, so it is compared again
            _check_identity(marker, identity, out)
    return folder


def _check_identity(marker: Path, identity: Mapping[str, Any], out: str | os.PathLike) -> None:
    """Refuse ``out`` unless its ``sweep.json`` is this sweep's identity (names aside)."""
    if not marker.is_file():
        raise UsageError(f"--out: {marker} is not a file; give another --out")
    try:
        earlier = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise UsageError(f"--out: cannot read {marker}: {error}") from None
    if not isinstance(earlier, dict):
        raise UsageError(
            f"--out: {marker} holds {type(earlier).__name__}, not a sweep's identity (a JSON "
            "object), so its parts cannot be matched to this sweep; give another --out"
        )
    difference = first_difference(
        {k: v for k, v in earlier.items() if k not in NOT_COMPARED},
        {k: v for k, v in identity.items() if k not in NOT_COMPARED},
    )
    if difference:
        raise UsageError(
            f"--out: {out} holds a different sweep ({earlier.get('sweep')!r}): "
            f"{difference}. A changed sweep needs a new folder: give another --out "
            "(or delete this one to start over)"
        )


def _create_once(identity: Mapping[str, Any], marker: Path) -> None:
    """Write ``sweep.json`` whole, unless it exists by then (two sweeps starting at once).

    A hard link of a finished temporary file creates the name atomically and only if it is
    missing; where the filesystem has no hard links the file is written atomically instead.
    """
    from social_affect.traces import write_json

    temporary = marker.with_name(f".{marker.name}.{os.getpid()}.tmp")
    write_json(identity, temporary)
    try:
        os.link(temporary, marker)
    except FileExistsError:
        pass
    except OSError:  # no hard links here
        os.replace(temporary, marker)
    finally:
        temporary.unlink(missing_ok=True)


def first_difference(old: Any, new: Any, path: str = "") -> str | None:
    """The first key path where two JSON values differ, with both values, or None."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in [*old, *(k for k in new if k not in old)]:
            where = f"{path}.{key}" if path else str(key)
            if key not in new:
                return f"{where} is gone (was {_short(old[key])})"
            if key not in old:
                return f"{where} is new ({_short(new[key])})"
            found = first_difference(old[key], new[key], where)
            if found:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            found = first_difference(a, b, f"{path}[{i}]")
            if found:
                return found
        return None
    if old == new and type(old) is type(new):
        return None
    return f"{path or 'the sweep'}: {_short(old)} → {_short(new)}"


def _short(value: Any) -> str:
    text = json.dumps(value)
    return text if len(text) <= 80 else text[:77] + "..."


@contextlib.contextmanager
def exclusive(folder: Path) -> Iterator[None]:
    """Hold a lock on the folder's ``sweep.json`` so two sweeps never write one folder."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    with open(folder / SWEEP_JSON, "rb") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise UsageError(
                f"--out: another sweep is running into {folder}; wait for it or stop it"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def remove_stale_temporaries(parts: Path) -> int:
    """Temporary files of writes cut short (a worker killed mid-write); never a part."""
    stale = list(parts.glob(".*.tmp"))
    for path in stale:
        path.unlink(missing_ok=True)
    return len(stale)


class Log:
    """``log.jsonl``: one JSON object per line, appended and flushed line by line."""

    def __init__(self, path: Path) -> None:
        self._handle = open(path, "a", encoding="utf-8")  # closed in close()

    def write(self, event: str, **fields_: Any) -> None:
        record = {"event": event, "time": round(time.time(), 3), **fields_}
        self._handle.write(json.dumps(record, default=json_default) + "\n")
        self._handle.flush()

    def close(self) -> None:
        self._handle.close()


def world_block(resolved: ResolvedExperiment) -> dict[str, Any]:
    """The graph as the ``run`` command writes it (name, edges), plus ``num_nodes``."""
    from experiments.run_command import world_block as run_world_block

    return {**run_world_block(resolved), "num_nodes": resolved.num_nodes}


def provenance(sweep: Sweep, backend: Mapping[str, Any], status: str) -> dict[str, Any]:
    """``provenance.json``: versions, command line, how it ran, and every cell's setup."""
    from experiments.outputs import provenance_header

    cells = {}
    for cell in sweep.cells:
        first = sweep.resolved[(cell.id, sweep.conditions[0])]
        cells[cell.id] = {
            "overrides": dict(cell.overrides),
            "conditions": {c: sweep.resolved[(cell.id, c)].as_dict() for c in sweep.conditions},
            "values": {c: dict(sweep.columns(cell.id, c)) for c in sweep.conditions},
            "world": world_block(first),
        }
    cells = plain_json(cells)
    return {
        **provenance_header("sweep"),
        "status": status,
        "run_with": dict(backend),
        "sweep": sweep.name,
        "description": sweep.description,
        "experiment": sweep.experiment.name,
        "seeds": list(sweep.seeds),
        "conditions": list(sweep.conditions),
        "fields": list(sweep.fields),
        "seed_scheme": "SeedSequence(seed).spawn: world first, then agent_0, agent_1, ...",
        "cells": cells,
    }


def write_provenance(folder: Path, sweep: Sweep, backend: Mapping[str, Any], status: str) -> None:
    """Write :func:`provenance` to ``folder/provenance.json``."""
    from social_affect.traces import write_json

    write_json(provenance(sweep, backend, status), folder / "provenance.json")
