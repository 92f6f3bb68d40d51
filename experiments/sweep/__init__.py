"""Sweeps: a grid of experiments run as independent tasks on a local pool or a Dask cluster.

A sweep file (TOML) names a base experiment, the fields to vary and the seeds::

    name = "contagion_sweep"             # optional; default: the file's stem
    description = "..."                  # optional
    experiment = "empathy"               # a preset name or a .toml path (relative to this file)
    conditions = ["contagion", "tom_contagion"]   # optional; default: all of the base's
    seeds = 5                            # 0..4; or a list [0, 3, 7]; or { start = 100, count = 50 }

    [grid]                               # every combination (itertools.product)
    "agents.count" = [2, 4]              # a list: the values to try (a swept field)
    "agents.contagion" = [0, 0.5, 1]
    "world.steps" = 20                   # a scalar: one value for every cell (not swept)

or, instead of ``[grid]``, an explicit table of cells::

    [[cells]]
    "agents.count" = 2
    "agents.contagion" = 0.5

    [[cells]]
    "agents.count" = 8

Keys are the experiment's dotted keys (``agents.<field>``, ``world.<field>``,
``world.graph_params.<key>``), as in its ``[conditions]``; TOML's nested form
(``[grid.agents]``) reads the same. In ``[grid]`` a list always means values to try, so a
setting whose value is itself a list or a table is written inside a list
(``"world.start" = [[0, 1], [2, 3]]``, ``"agents.prior" = [{ remembered = 6 }]``).
Precedence is base experiment < condition < cell.

Every cell × condition is resolved by the experiment before any task runs, so an unknown key,
a wrong type or a value the experiment rejects fails at once, naming the cell and the key.
Sizes are bounded, checked before anything is built: at most :data:`MAX_SEEDS` seeds (each
in ``0..MAX_SEED``), :data:`MAX_CELLS` cells and :data:`MAX_TASKS` tasks; the experiment
bounds ``agents.count`` and ``world.steps`` (:data:`experiments.experiment.MAX_AGENTS`,
:data:`~experiments.experiment.MAX_STEPS`).

A cell's id is a function of its values alone: ``name=value`` for each swept field it sets,
joined by ``_``, each field by the shortest tail of its key no other swept field shares
(``count=2_contagion=0.5``); 1 and 1.0 are one value; a value that is not file-safe as
written gets a hash of the exact values appended.

Tasks
-----
One task is one (cell, condition, seed). The one worker function, :func:`run_task`, runs the
runner (:func:`experiments.simulation.run_table`, ``run_one`` as an Arrow table) on one BLAS
thread, sets ``run_id`` to ``<experiment>.<cell>-<condition>-seed<seed>``, adds a ``cell``
column and one column per swept field (holding the resolved value), and writes
``DIR/parts/<cell>-<condition>-seed<seed>.parquet`` atomically. A part holds no timing or
host columns (those go to ``DIR/log.jsonl``), so its bytes are the same whichever executor
ran it. The tasks are mapped by one code path onto a :class:`concurrent.futures.Executor`: a
local :class:`~concurrent.futures.ProcessPoolExecutor`, or ``dask.distributed``'s
``Client.get_executor()`` for ``--scheduler``.

A task that raises is reported with its cell, condition, seed and the worker's traceback;
the others carry on, and the command exits 1 listing the failures. A worker process that
dies is replaced and its task run again (Dask's scheduler does this itself; the local pool
pins the death on its task by rerunning the suspects alone, see :func:`map_tasks`). Ctrl-C
(or SIGTERM) cancels what is pending and stops the workers; every part on disk is whole, and
the same command resumes.

The folder
----------
``DIR/sweep.json`` is the sweep's identity: the resolved sweep (every cell × condition's
resolved experiment and the seeds), not how it is run. A rerun of the same sweep skips the
parts already written; a different sweep into the same folder is refused, naming the first
difference. ``provenance.json`` adds versions, the command line and times, and per cell its
overrides, resolved conditions and world (``cells.<cell>.world.edges``). At the end
``summary.csv`` holds, per (cell, condition) and measure, the mean over the seeds done with
a 95% interval, and ``summary.md`` the main measures as one table.

The package
-----------
One job per module, in the order a sweep goes through them:

* :mod:`~experiments.sweep.values`: values as JSON text and trace columns, 1 and 1.0 as one;
* :mod:`~experiments.sweep.cells`: the ``[grid]`` product or the ``[[cells]]`` rows, cell ids;
* :mod:`~experiments.sweep.spec`: the sweep file → a frozen, validated :class:`Sweep`;
* :mod:`~experiments.sweep.folder`: the folder, its lock, ``sweep.json``, the log, provenance;
* :mod:`~experiments.sweep.summary`: per-run measures and the per-cell summary tables;
* :mod:`~experiments.sweep.tasks`: the one worker function and the part it writes;
* :mod:`~experiments.sweep.executors`: the local process pool and Dask, one code path;
* :mod:`~experiments.sweep.run`: a sweep run into its folder (resume, failures, Ctrl-C);
* :mod:`~experiments.sweep.cli`: the ``social-affect sweep`` command, :func:`command`.
"""

from __future__ import annotations

from experiments.sweep.cells import MAX_CELLS, Cell
from experiments.sweep.cli import command
from experiments.sweep.executors import MAX_ATTEMPTS, MAX_IN_FLIGHT, connect, map_tasks
from experiments.sweep.folder import LOG, PARTS, SWEEP_JSON, part_path, prepare_folder
from experiments.sweep.run import SweepResult, echo_failure, run_sweep
from experiments.sweep.spec import (
    MAX_SEED,
    MAX_SEEDS,
    MAX_TASKS,
    Sweep,
    Task,
    load_sweep,
    sweep_from_dict,
    sweep_preset_names,
)
from experiments.sweep.summary import (
    SUMMARY_MEASURES,
    part_outcomes,
    summarise,
    summary_markdown,
    write_summary,
)
from experiments.sweep.tasks import run_task

__all__ = [
    "LOG",
    "MAX_ATTEMPTS",
    "MAX_CELLS",
    "MAX_IN_FLIGHT",
    "MAX_SEED",
    "MAX_SEEDS",
    "MAX_TASKS",
    "PARTS",
    "SUMMARY_MEASURES",
    "SWEEP_JSON",
    "Cell",
    "Sweep",
    "SweepResult",
    "Task",
    "command",
    "connect",
    "echo_failure",
    "load_sweep",
    "map_tasks",
    "part_outcomes",
    "part_path",
    "prepare_folder",
    "run_sweep",
    "run_task",
    "summarise",
    "summary_markdown",
    "sweep_from_dict",
    "sweep_preset_names",
    "write_summary",
]
