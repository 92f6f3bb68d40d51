"""``social-affect analyse PATH... [--out DIR] [--force]``: metrics, figures and a report.

PATH is any of:

* a traces file (Parquet, the trace schema), with ``provenance.json`` beside it if there;
* a run folder (``traces.parquet`` + ``provenance.json``, as ``run`` and ``paper`` write);
* a sweep folder (``parts/*.parquet`` + ``provenance.json`` with ``cells.<cell>.world``):
  every cell is analysed on its own graph, and the cells are compared.

The graph comes from ``provenance.json`` (``world.edges``; a sweep: ``cells.<cell>.world``).

Outputs (staged beside ``--out`` and swapped in together; default ``PATH/analysis`` for one
folder, the file's folder ``/analysis`` for one traces file):

* ``steps.csv`` / ``steps.parquet`` — :func:`social_affect.metrics.step_metrics`: one row per
  (run_id, t) with ``synchrony``, ``synchrony_weighted`` and every other per-step metric that
  applies;
* ``<metric>.csv`` / ``<metric>.parquet`` for every other metric of
  :data:`social_affect.metrics.METRICS` that applies (``label_occupancy``, ``run_outcomes``,
  ``task_outcomes``, ``contagion``, ...), and ``not_applicable.csv`` naming those that do not,
  with the reason;
* the figures as PNG (and one animated GIF per analysed group);
* ``report.html`` — self-contained: every figure embedded, tables, each source's provenance,
  what each metric means and what does not apply;
* ``provenance.json`` — what ran, on which paths, when (the only file holding times and
  paths).

Every file but ``provenance.json`` is a function of the inputs, byte for byte.

Modules, in the order an analysis uses them:

* :mod:`~experiments.analyse.sources` — read each PATH and the graphs its provenance names;
* :mod:`~experiments.analyse.groups` — what is analysed together (a source, a sweep cell);
* :mod:`~experiments.analyse.tables` — every metric over every group, and what does not apply;
* :mod:`~experiments.analyse.figures` — which figures, and how each is drawn;
* :mod:`~experiments.analyse.report` — the summary tables and the report's arrangement;
* :mod:`~experiments.analyse.html` — the report's content types and its HTML rendering;
* :mod:`~experiments.analyse.browser` — a headless-Chromium check and the README screenshot;
* :mod:`~experiments.analyse.cli` — :func:`analyse`, provenance and the ``analyse`` command.
"""

from experiments.analyse.cli import analyse, command, provenance
from experiments.analyse.figures import (
    GIF_MAX_FRAMES,
    MAX_CONDITION_FIGURES,
    MAX_GROUP_FIGURES,
    FigureJob,
    figure_jobs,
)
from experiments.analyse.groups import Group, groups_of
from experiments.analyse.report import TABLE_PREVIEW_ROWS, build_report, wide_summary
from experiments.analyse.sources import (
    PARTS,
    PROVENANCE,
    TRACES,
    Graph,
    Source,
    default_out,
    load_source,
)
from experiments.analyse.tables import (
    BAND_COLUMNS,
    COUNT_COLUMNS,
    STEP_COLUMNS,
    Tables,
    compute_tables,
)

__all__ = [
    "BAND_COLUMNS",
    "COUNT_COLUMNS",
    "GIF_MAX_FRAMES",
    "MAX_CONDITION_FIGURES",
    "MAX_GROUP_FIGURES",
    "PARTS",
    "PROVENANCE",
    "STEP_COLUMNS",
    "TABLE_PREVIEW_ROWS",
    "TRACES",
    "FigureJob",
    "Graph",
    "Group",
    "Source",
    "Tables",
    "analyse",
    "build_report",
    "command",
    "compute_tables",
    "default_out",
    "figure_jobs",
    "groups_of",
    "load_source",
    "provenance",
    "wide_summary",
]
