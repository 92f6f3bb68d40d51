"""The paper reproduction: five scenarios × seeds → traces, report and figures.

Outputs (staged beside ``out`` and swapped in together, see :mod:`experiments.outputs`):

* ``traces.parquet`` — one row per scenario × seed × t (the trace schema, docs/design.md);
* ``provenance.json`` — what produced the run: versions, git commit, command line, time,
  resolved scenarios, seeds, horizon, which ``q_object`` index is "absent";
* ``report.md`` — per scenario a verdict on the paper's Table 2 row (``agrees``,
  ``agrees in part``, ``differs``) with its evidence and seeds, the paper's other claims as
  measured, the spread over seeds and how many seeds meet each reproduction criterion;
* figures: ``paper_fig2_graph.png`` (the graph), ``paper_fig4_s1_s3.png`` and
  ``paper_fig5_s4_s5.png`` (the paper's side-by-side circumplex panels),
  ``paper_s<k>_circumplex.png`` (each scenario's representative seed, the other seeds faint
  behind) and ``paper_s3_beliefs.png`` (Fig. 3); PNG at 100 dpi unless ``--format``
  (``png,svg,pdf``, any of them) and ``--dpi`` ask otherwise, each format beside the others.

Every file but ``provenance.json`` is a function of (seeds, horizon, formats, dpi), byte for
byte (SVG and PDF too: no dates, fixed ids; :func:`social_affect.plotting.save_figure`).

Modules, in the order a run uses them:

* :mod:`~experiments.paper.running` — run the five scenarios over seeds (with input limits);
* :mod:`~experiments.paper.runs` — single runs read back from the traces, the typical seed;
* :mod:`~experiments.paper.criteria` — per-run reproduction criteria, cross-scenario
  comparisons;
* :mod:`~experiments.paper.judging` — each run's narrative against its Table 2 row;
* :mod:`~experiments.paper.other_claims` — the paper's other claims, measured;
* :mod:`~experiments.paper.text` — numbers and seed lists in the report's prose;
* :mod:`~experiments.paper.report` — ``report.md``;
* :mod:`~experiments.paper.figures` — the figures;
* :mod:`~experiments.paper.cli` — provenance, :func:`reproduce` and the ``paper`` command.
"""

from experiments.paper.cli import DEFAULT_OUT, command, provenance, reproduce
from experiments.paper.criteria import (
    COMPARISONS,
    CRITERIA,
    NEGATIVE_LABELS,
    REMEMBERED_WRONG_NODE,
    Comparison,
    Context,
    Criterion,
    compare,
    evaluate,
)
from experiments.paper.figures import write_figures
from experiments.paper.judging import (
    NEUTRAL_RADIUS,
    VERDICT_SHARE,
    PaperStage,
    SeedVerdict,
    judge_run,
    paper_stages,
    scenario_verdict,
    verdicts,
)
from experiments.paper.other_claims import (
    EQUAL_VALENCE,
    NEARLY_180,
    SPIKE_WINDOW,
    ClaimResult,
    claims,
)
from experiments.paper.report import PHASE_JUMP, report_markdown, spread_notes
from experiments.paper.running import (
    MAX_HORIZON,
    MAX_SEEDS,
    SECONDS_PER_SEED,
    SECONDS_PER_SEED_AND_HORIZON,
    check_inputs,
    estimated_seconds,
    run_all,
)
from experiments.paper.runs import first_visible_t, representative_seed, runs_of

__all__ = [
    "COMPARISONS",
    "CRITERIA",
    "DEFAULT_OUT",
    "EQUAL_VALENCE",
    "MAX_HORIZON",
    "MAX_SEEDS",
    "NEARLY_180",
    "NEGATIVE_LABELS",
    "NEUTRAL_RADIUS",
    "PHASE_JUMP",
    "REMEMBERED_WRONG_NODE",
    "SECONDS_PER_SEED",
    "SECONDS_PER_SEED_AND_HORIZON",
    "SPIKE_WINDOW",
    "VERDICT_SHARE",
    "ClaimResult",
    "Comparison",
    "Context",
    "Criterion",
    "PaperStage",
    "SeedVerdict",
    "check_inputs",
    "claims",
    "command",
    "compare",
    "estimated_seconds",
    "evaluate",
    "first_visible_t",
    "judge_run",
    "paper_stages",
    "provenance",
    "report_markdown",
    "representative_seed",
    "reproduce",
    "run_all",
    "runs_of",
    "scenario_verdict",
    "spread_notes",
    "verdicts",
    "write_figures",
]
