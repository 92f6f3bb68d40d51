"""Agent-steps per second: the exact recursion against the enumerating evaluator.

One agent-step is everything the agent does per observation — exact inference, the emotion
readout, planning and action sampling, Python overhead included — on the paper's model
(scenario 3's belief at t = 0, the object believed at node 6). Both planners run side by side
in this one process so their ratio is measured under the same load. A last table shows the
recursion batched over many agents in one numpy call (planning only).

A second part times :func:`social_affect.population.population_step` (inference with the
social channel, readout, contagion, planning and selection for every agent in one call) on a
10 x 10 grid at horizon 4, agent i at node i mod 100, each agent seeing everyone within one
hop; the env step is not included (``benchmarks/agents.py`` times the whole loop).

Before and after. The step, the 10 x 10 grid's single-agent loop (as the baseline line of
``benchmarks/agents.py`` runs it: 30 steps of agent_step and next_prior) and the batched
recursion are also timed on the code as it was before the single step was compiled (commit
``BEFORE``, materialised with ``git archive`` into a temporary directory and run in a
subprocess of this script), alternating with this checkout round by round, so both see the
same load; the lines ``before/after`` give the ratio.

Run: ``python benchmarks/planning.py [--horizons 1 2 3 4] [--seconds 1.0] [--population-only]
[--skip-enumerator] [--no-before]``
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from social_affect.agent import agent_step
from social_affect.planning import node_tables, recursive_log_marginals
from social_affect.scenarios import PAPER_SCENARIOS, scenario_model
from social_affect.spec import AgentSpec, Prior
from social_affect.worlds import paper_world

TARGET_MS = 0.15
BEFORE = "2b94052"  # the commit before the single step's kernels (issue 18)
ROUNDS = 3  # before/after alternate this many times; the best round of each is kept


def timed_rate(call, seconds: float, min_calls: int = 3) -> tuple[float, float]:
    """Repeat ``call()`` for about ``seconds``: calls per second by the wall clock and by this
    process's CPU time (steadier when other work loads the machine)."""
    calls, start, start_cpu = 0, time.perf_counter(), time.process_time()
    while True:
        call()
        calls += 1
        elapsed = time.perf_counter() - start
        if calls >= min_calls and elapsed >= seconds:
            return calls / elapsed, calls / max(time.process_time() - start_cpu, 1e-9)


def step_rates(model, agent, planner: str, seconds: float, min_steps: int = 3):
    """Agent-steps per second (wall, CPU), one agent-step repeated for about ``seconds``."""
    rng = np.random.default_rng(0)
    obs = (0, 1)  # at node 0, object not visible
    agent_step(model, agent, model.D, obs, rng, planner=planner)  # warm caches
    return timed_rate(
        lambda: agent_step(model, agent, model.D, obs, rng, planner=planner), seconds, min_steps
    )


def steps_per_second(model, agent, planner: str, seconds: float, min_steps: int = 3) -> float:
    """Repeat one agent-step for about ``seconds`` and return the rate (wall clock)."""
    return step_rates(model, agent, planner, seconds, min_steps)[0]


def batched_planning_rates(model, horizon: int, agents: int, seconds: float):
    """Agent-plans per second (wall, CPU), ``agents`` agents planning in one call, the node
    EFE included."""
    tables = node_tables(model)
    rng = np.random.default_rng(1)
    beliefs = rng.dirichlet(np.ones(model.num_states[1]), size=agents)
    current = rng.integers(0, model.num_states[0], size=agents)
    gammas = np.full(agents, 16.0)  # one precision and one horizon per agent, as a population has
    horizons = np.full(agents, horizon)

    def plan() -> None:
        g = tables.node_efe(beliefs)[:, None, :]  # the object belief is static: one step
        recursive_log_marginals(g, current, tables, gammas, horizons)

    wall, cpu = timed_rate(plan, seconds, 1)
    return wall * agents, cpu * agents


def batched_planning_rate(model, horizon: int, agents: int, seconds: float) -> float:
    """Agent-plans per second (wall clock) of :func:`batched_planning_rates`."""
    return batched_planning_rates(model, horizon, agents, seconds)[0]


def grid_planning_rates(agents: int, seconds: float, horizon: int = 4):
    """Agent-plans per second (wall, CPU) of :func:`plan_batch` as the population step calls
    it: the 10 x 10 grid's tables, per-agent gamma and H arrays, a reused Scratch; the
    per-node EFE is given (the population computes its own)."""
    from social_affect.planning import Scratch, plan_batch
    from social_affect.population import build_population
    from social_affect.worlds import grid_world

    world = grid_world(10, 10)
    n = world.num_nodes
    uniform = np.full(n + 1, 1.0 / (n + 1))
    tables = build_population(world, [AgentSpec(prior=Prior.given(uniform, True))]).groups[0].tables
    rng = np.random.default_rng(2)
    g = rng.random((agents, 1, n))
    current = rng.integers(0, n, size=agents)
    gammas, horizons = np.full(agents, 16.0), np.full(agents, horizon)
    scratch = Scratch()
    plan_batch(g, current, tables, gammas, horizons, scratch)
    wall, cpu = timed_rate(
        lambda: plan_batch(g, current, tables, gammas, horizons, scratch), seconds, 1
    )
    return wall * agents, cpu * agents


def grid_walk_rates(seconds: float, steps: int = 30) -> tuple[float, float]:
    """Agent-steps per second (wall, CPU) of one agent searching the 10 x 10 grid at H = 4,
    ``steps`` steps of agent_step and next_prior per run, a fresh model and seed each run."""
    from social_affect.agent import next_prior
    from social_affect.scenarios import search_model
    from social_affect.worlds import grid_world, move_targets

    world, settings = grid_world(10, 10), AgentSpec(horizon=4)
    moves, seeds = move_targets(world.adjacency), iter(range(10**9))

    def run() -> None:
        model, rng = search_model(world, settings), np.random.default_rng(next(seeds))
        node, prior = 0, model.D
        for _ in range(steps):
            step = agent_step(model, settings, prior, (node, 0 if node == 55 else 1), rng)
            prior = next_prior(model, step.qs, step.action)
            node = int(moves[node, step.action])

    run()  # warm caches
    wall, cpu = timed_rate(run, seconds, 1)
    return wall * steps, cpu * steps


def measure(kind: str, seconds: float) -> tuple[float, float]:
    """One figure (wall, CPU) by name: ``step``, ``grid_step``, ``paper_batch`` or
    ``grid_batch`` (H = 4, 1,000 agents for the batches)."""
    if kind == "step":
        model = scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world())
        return step_rates(model, AgentSpec(horizon=4), "recursion", seconds)
    if kind == "grid_step":
        return grid_walk_rates(seconds)
    if kind == "paper_batch":
        model = scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world())
        return batched_planning_rates(model, 4, 1000, seconds)
    return grid_planning_rates(1000, seconds)


def before_checkout(directory: Path) -> Path | None:
    """The ``social_affect`` package at :data:`BEFORE`, extracted under ``directory``."""
    root = Path(__file__).resolve().parents[1]
    archive = subprocess.run(
        ["git", "-C", str(root), "archive", BEFORE, "social_affect"],
        capture_output=True,
        check=False,
    )
    if archive.returncode != 0:
        return None
    subprocess.run(["tar", "-x", "-C", str(directory)], input=archive.stdout, check=True)
    return directory


def measure_before(checkout: Path, kind: str, seconds: float) -> tuple[float, float]:
    """:func:`measure` in a subprocess that imports ``social_affect`` from ``checkout``."""
    env = dict(os.environ, PYTHONPATH=str(checkout))
    command = [sys.executable, __file__, "--worker", kind, "--seconds", str(seconds)]
    out = subprocess.run(command, env=env, capture_output=True, text=True, check=True).stdout
    origin, wall, cpu = out.split()
    if not origin.startswith(str(checkout)):
        raise RuntimeError(f"the before side imported social_affect from {origin}")
    return float(wall), float(cpu)


def before_after_table(seconds: float) -> None:
    """The step and the batched recursion, before (:data:`BEFORE`) and after, alternating."""
    from threadpoolctl import threadpool_limits

    with tempfile.TemporaryDirectory() as tmp:
        checkout = before_checkout(Path(tmp))
        if checkout is None:
            print(f"\nbefore/after: commit {BEFORE} is not in this repository; skipped")
            return
        kinds = {
            "step": "agent-step, paper model, H = 4 (agent-steps/s)",
            "grid_step": "agent-step + next_prior, 10x10 grid, H = 4 (agent-steps/s)",
            "paper_batch": "node EFE + recursion, paper model, 1,000 agents (agent-plans/s)",
            "grid_batch": "plan_batch, 10x10 grid, 1,000 agents (agent-plans/s)",
        }
        best = {(kind, side): (0.0, 0.0) for kind in kinds for side in ("before", "after")}
        with threadpool_limits(limits=1, user_api="blas"):
            for _ in range(ROUNDS):
                for kind in kinds:
                    for side, rates in (
                        ("before", measure_before(checkout, kind, seconds)),
                        ("after", measure(kind, seconds)),
                    ):
                        best[kind, side] = tuple(map(max, best[kind, side], rates))
    print(f"\nbefore ({BEFORE}) / after, alternating, best of {ROUNDS} rounds, one BLAS thread")
    print("by the wall clock, and (in brackets) by each process's CPU time")
    print(f"{'':66} {'before':>19} {'after':>19} {'speed-up':>15}")
    for kind, what in kinds.items():
        (old, old_cpu), (new, new_cpu) = best[kind, "before"], best[kind, "after"]
        print(
            f"{what:66} {old:>8,.0f} ({old_cpu:>8,.0f}) {new:>8,.0f} ({new_cpu:>8,.0f}) "
            f"{new / old:>5.2f}x ({new_cpu / old_cpu:>5.2f}x)"
        )
    (step, step_cpu), (old_step, old_step_cpu) = best["step", "after"], best["step", "before"]
    verdict = "meets" if 1e3 / step <= TARGET_MS else "misses"
    verdict_cpu = "meets" if 1e3 / step_cpu <= TARGET_MS else "misses"
    (walk, walk_cpu), (old_walk, old_walk_cpu) = (best["grid_step", s] for s in ("after", "before"))
    print(
        f"before/after: single agent on the 10x10 grid at H = 4 {old_walk:,.0f} -> {walk:,.0f} "
        f"agent-steps/s wall ({old_walk_cpu:,.0f} -> {walk_cpu:,.0f} CPU)"
    )
    grid, grid_cpu = best["grid_batch", "after"]
    paper, paper_cpu = best["paper_batch", "after"]
    print(
        f"before/after: agent-step at H = 4 {1e3 / old_step:.3f} -> {1e3 / step:.3f} ms wall "
        f"({1e3 / old_step_cpu:.3f} -> {1e3 / step_cpu:.3f} ms CPU); {verdict} the {TARGET_MS} ms "
        f"target by the wall clock, {verdict_cpu} it by CPU time; load average "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    print(
        f"before/after: at 1,000 agents {1e6 / grid:.2f} us/agent-plan wall "
        f"({1e6 / grid_cpu:.2f} CPU) for plan_batch on the 10x10 grid, {1e6 / paper:.2f} "
        f"({1e6 / paper_cpu:.2f}) for node EFE + recursion on the paper model"
    )


def population_rate(agents: int, tom: bool, seconds: float) -> tuple[float, float, float]:
    """Agent-steps per second of the batched step (no env), ToM and contagion on or off, by
    the wall clock and by this process's CPU time (steadier when other work loads the
    machine), and the mean number of labels seen per step."""
    from social_affect.population import (
        Seen,
        build_population,
        initial_beliefs,
        population_step,
    )
    from social_affect.worlds import grid_world, move_targets

    world = grid_world(10, 10)
    n = world.num_nodes
    uniform = np.full(n + 1, 1.0 / (n + 1))
    params = AgentSpec(prior=Prior.given(uniform, True), tom=tom, contagion=0.5 if tom else 0.0)
    pop = build_population(world, [params] * agents)
    within, targets = world.within_hops(1), move_targets(world.adjacency)
    rng = np.random.default_rng(0)
    beliefs = initial_beliefs(pop)
    nodes = np.arange(agents) % n
    labels = rng.integers(0, 8, size=agents)
    object_node = 37
    steps, elapsed, cpu, pairs = 0, 0.0, 0.0, 0
    while True:
        observer, sender = np.nonzero(within[nodes][:, nodes])  # the env's job: not timed
        keep = observer != sender
        observer, sender = observer[keep], sender[keep]
        seen = Seen(observer, sender, labels[sender], nodes[sender])
        visible = nodes == object_node
        draws = rng.random(agents)
        start, start_cpu = time.perf_counter(), time.process_time()
        step = population_step(pop, beliefs, nodes, visible, seen, draws)
        elapsed += time.perf_counter() - start
        cpu += time.process_time() - start_cpu
        beliefs, labels = step.beliefs, step.label
        nodes = targets[nodes, step.action]
        steps += 1
        pairs += seen.size
        if steps >= 3 and elapsed >= seconds:
            return steps * agents / elapsed, steps * agents / max(cpu, 1e-9), pairs / steps


def population_table(seconds: float) -> None:
    print("\npopulation_step (no env): 10x10 grid, H = 4, radius-1 sight, agent i at i mod 100")
    print("agent-steps/s by the wall clock and (in brackets) by this process's CPU time")
    print(f"{'agents':>7} {'tom off steps/s':>22} {'tom on steps/s':>22} {'labels seen/step':>17}")
    rates = {}
    for agents in (1, 10, 100, 1000):
        (off, off_cpu, _), (on, on_cpu, pairs) = (
            population_rate(agents, tom, seconds) for tom in (False, True)
        )
        rates[agents] = off, on
        print(
            f"{agents:>7} {off:>11,.0f} ({off_cpu:>8,.0f}) {on:>11,.0f} ({on_cpu:>8,.0f}) "
            f"{pairs:>17,.0f}"
        )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    off, on = rates[1000]
    print(
        f"population agent-steps/s at 1000 agents: tom off {off:,.0f}, tom on {on:,.0f}; "
        f"peak RSS {peak:,.0f} MB"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizons", type=int, nargs="+", default=[1, 2, 3, 4])
    parser.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    parser.add_argument("--population-only", action="store_true", help="only the batched step")
    parser.add_argument(
        "--skip-enumerator", action="store_true", help="no enumerator column (H = 4: ~10 s/step)"
    )
    parser.add_argument("--no-before", action="store_true", help="no before/after table")
    parser.add_argument(
        "--worker",
        choices=["step", "grid_step", "paper_batch", "grid_batch"],
        help=argparse.SUPPRESS,
    )
    args = parser.parse_args()
    if args.worker:  # one figure for before_after_table, from whichever social_affect is found
        import social_affect

        print(Path(social_affect.__file__).resolve(), *measure(args.worker, args.seconds))
        return
    if args.population_only:
        population_table(args.seconds)
        return
    model = scenario_model(PAPER_SCENARIOS["paper_s3"], paper_world())
    print("agent-step = inference + readout + planning + sampling, paper model (13 nodes)")
    print(
        f"{'H':>2} {'policies':>9} {'recursion steps/s':>18} {'ms/step':>8} "
        f"{'enumerator steps/s':>19} {'ms/step':>9} {'ratio':>8}"
    )
    for horizon in args.horizons:
        agent = AgentSpec(horizon=horizon)
        fast = steps_per_second(model, agent, "recursion", args.seconds)
        if args.skip_enumerator:
            print(f"{horizon:>2} {13**horizon:>9} {fast:>18.0f} {1e3 / fast:>8.3f}")
        else:
            slow = steps_per_second(model, agent, "enumerate", args.seconds, min_steps=1)
            print(
                f"{horizon:>2} {13**horizon:>9} {fast:>18.0f} {1e3 / fast:>8.3f} {slow:>19.1f} "
                f"{1e3 / slow:>9.2f} {fast / slow:>7.0f}x"
            )
        if horizon == 4:
            verdict = "meets" if 1e3 / fast <= TARGET_MS else "misses"
            print(
                f"   horizon 4: {1e3 / fast:.3f} ms per agent-step {verdict} the "
                f"{TARGET_MS} ms target"
            )
    print("\nrecursion batched over agents (planning only, horizon 4)")
    print(f"{'agents':>7} {'agent-plans/s':>14} {'us/agent':>9} {'10x10 grid':>14} {'us/agent':>9}")
    for agents in (1, 10, 100, 1000):
        rate = batched_planning_rate(model, 4, agents, args.seconds / 2)
        grid = grid_planning_rates(agents, args.seconds / 2)[0]
        print(f"{agents:>7} {rate:>14.0f} {1e6 / rate:>9.2f} {grid:>14.0f} {1e6 / grid:>9.2f}")
    if not args.no_before:
        before_after_table(args.seconds)
    population_table(args.seconds)


if __name__ == "__main__":
    main()
