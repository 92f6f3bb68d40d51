"""``social-affect paper``: check the inputs, run, and write every output into one folder."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from experiments import UsageError
from experiments.outputs import provenance_header, staged_output
from experiments.paper.criteria import evaluate
from experiments.paper.report import report_markdown
from experiments.paper.running import check_inputs, estimated_seconds
from social_affect.scenarios import PAPER_SCENARIOS, scenario_model
from social_affect.traces import write_json, write_text, write_traces
from social_affect.worlds import PAPER_EDGES

DEFAULT_OUT = Path("outputs/paper")


def provenance(seeds: int, horizon: int, driver: str, argv: Sequence[str] | None = None) -> dict:
    """What produced the outputs: the shared header, then the run's own settings."""
    scenarios = {}
    for name, scenario in PAPER_SCENARIOS.items():
        resolved = scenario.with_horizon(horizon)
        states = scenario_model(resolved).state_labels[1]
        scenarios[name] = {
            **{k: v for k, v in asdict(resolved).items() if k != "agent"},
            "agent": resolved.agent.as_dict(),
            "q_object_states": list(states),
            "q_object_absent_index": states.index("absent") if "absent" in states else None,
        }
    return {
        **provenance_header("paper", argv),
        "seeds": list(range(seeds)),
        "seed_scheme": "SeedSequence(seed).spawn: world first, then agent_0",
        "horizon": horizon,
        "driver": driver,
        "world": {"name": "paper", "edges": [list(e) for e in PAPER_EDGES]},
        "planner": "auto: exact backward recursion where it applies, else enumeration",
        "q_object": (
            "posterior over the object factor: one entry per node 0..N-1, then 'absent' "
            "when the scenario's model has that state (q_object_absent_index)"
        ),
        "scenarios": scenarios,
    }


def reproduce(
    seeds: int = 10,
    horizon: int = 4,
    out: str | Path = DEFAULT_OUT,
    progress: bool | None = None,
    force: bool = False,
    argv: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Run the paper reproduction and write every output into ``out``.

    The folder is checked before any run, the outputs are staged beside it and swapped in
    together (:func:`experiments.outputs.staged_output`).

    Returns
    -------
    dict
        Output name → final path.
    """
    # run_all and write_figures are looked up on the package, where tests stand in for them
    from experiments import paper

    check_inputs(seeds, horizon)
    with staged_output(out, force=force, command="paper") as stage:
        traces = paper.run_all(seeds, horizon, progress=progress)
        table = evaluate(traces)
        written = [
            write_traces(traces, stage / "traces.parquet"),
            write_text(report_markdown(traces, table, horizon), stage / "report.md"),
            *paper.write_figures(traces, stage),
            write_json(provenance(seeds, horizon, "env", argv), stage / "provenance.json"),
        ]
    final = Path(out)
    return {path.stem: final / path.name for path in written}


def command(args) -> int:
    """``social-affect paper``: check the inputs and the folder, then reproduce."""
    try:
        check_inputs(args.seeds, args.horizon)
    except ValueError as error:
        raise UsageError(str(error)) from None
    estimate = estimated_seconds(args.seeds, args.horizon)
    if estimate > 30:
        print(
            f"{len(PAPER_SCENARIOS) * args.seeds} runs at horizon {args.horizon}: expect about "
            f"{math.ceil(estimate / 60)} min",
            file=sys.stderr,
        )
    started = time.perf_counter()
    outputs = reproduce(
        seeds=args.seeds, horizon=args.horizon, out=args.out, force=getattr(args, "force", False)
    )
    print(f"wrote {len(outputs)} files to {args.out} in {time.perf_counter() - started:.1f} s:")
    for path in outputs.values():
        print(f"  {path}")
    print(f"see {outputs['report']} for the reproduction report")
    return 0
