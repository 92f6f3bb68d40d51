"""The paper's figures: the graph, each scenario's representative seed on the circumplex
(other seeds faint behind), the S1 | S3 and S4 | S5 panels (Figs. 4 and 5) and S3's beliefs.

Each is written in every format asked for (``--format``, default PNG) at ``--dpi`` (default
100, the resolution the PNGs have always had, so the default PNGs keep their bytes), through
:func:`social_affect.plotting.save_figure`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from experiments.paper.runs import representative_seed, runs_of
from social_affect.scenarios import PAPER_SCENARIOS, scenario_model, scenario_world
from social_affect.worlds import PAPER_EDGES

PANEL_FIGURES = (
    ("paper_fig4_s1_s3", ("paper_s1", "paper_s3"), "Impact of priors (Fig. 4)"),
    ("paper_fig5_s4_s5", ("paper_s4", "paper_s5"), "Object presence (Fig. 5)"),
)
"""The paper's side-by-side figures: file stem, the two scenarios, title."""
DEFAULT_DPI = 100
"""The figures' resolution unless ``--dpi`` says otherwise."""


def _others(traces: pd.DataFrame, name: str, seed: int) -> pd.DataFrame:
    mine = traces[(traces["scenario"] == name) & (traces["seed"] != seed)]
    return mine.sort_values(["seed", "t"])


def write_figures(
    traces: pd.DataFrame, out: Path, formats: Sequence[str] = ("png",), dpi: int = DEFAULT_DPI
) -> list[Path]:
    """Draw every figure of the scenarios in ``traces`` into ``out``; the paths, in order.

    Each figure is written once per format of ``formats`` (any of
    :data:`social_affect.plotting.FIGURE_FORMATS`) at ``dpi``, its files side by side.
    """
    from social_affect import plotting

    formats = plotting.parse_formats(formats)  # before drawing anything
    dpi = plotting.check_dpi(dpi)

    def save(fig, stem: str) -> list[Path]:
        return plotting.save_figure(fig, out / stem, formats, dpi)

    paths = save(_graph_figure(plotting), "paper_fig2_graph")
    chosen = {}
    for name in PAPER_SCENARIOS:
        if (traces["scenario"] == name).any():
            chosen[name] = representative_seed(traces, name)
            for stem, fig in _scenario_figures(plotting, traces, name, chosen[name]):
                paths += save(fig, stem)
    for stem, pair, title in PANEL_FIGURES:
        if all(name in chosen for name in pair):
            paths += save(_panels_figure(plotting, traces, pair, chosen, title), stem)
    return paths


def _scenario_figures(plotting, traces: pd.DataFrame, name: str, seed: int):
    """One scenario's circumplex (its seed ``seed`` in front) and, for S3, its beliefs, as
    (file stem, Figure) pairs."""
    scenario = PAPER_SCENARIOS[name]
    run = runs_of(traces, name)[seed]
    figures = [
        (
            f"{name}_circumplex",
            plotting.circumplex_figure(
                run,
                title=f"{name} (seed {seed}): {scenario.description}",
                others=_others(traces, name, seed),
            ),
        )
    ]
    if name == "paper_s3":
        labels = scenario_model(scenario).state_labels[1]
        figures.append(
            (
                f"{name}_beliefs",
                plotting.beliefs_figure(
                    run,
                    object_node=scenario.object_node,
                    state_labels=labels,
                    title=f"{name} (seed {seed}): belief over the object",
                ),
            )
        )
    return figures


def _panels_figure(plotting, traces: pd.DataFrame, pair, chosen: dict[str, int], title: str):
    panels = [
        (
            runs_of(traces, name)[chosen[name]],
            _others(traces, name, chosen[name]),
            f"Scenario {name[-1]} (seed {chosen[name]}): {PAPER_SCENARIOS[name].description}",
        )
        for name in pair
    ]
    return plotting.circumplex_panels_figure(panels, title=title)


def _graph_figure(plotting):
    s1 = PAPER_SCENARIOS["paper_s1"]
    return plotting.graph_figure(
        PAPER_EDGES,
        scenario_world(s1).num_nodes,
        start_node=s1.start_node,
        object_node=s1.object_node,
        title="The search graph (Fig. 2a): the agent starts at 0; the object is at 5 in S1–S3",
    )
