"""Agent-steps per second and peak memory of whole multi-agent runs, 1 to 1,000 agents.

The setting: a 10x10 grid (100 nodes), horizon 4, honest displays and observed locations,
``observe_others = "radius"`` with radius 1, agent i starting at node i mod 100, the object
at a random node, T = 30 rows per run; theory of mind off, on with the like-me reader, and
on with the tracked reader (``tom_model``).

What is timed is the whole step loop of :mod:`experiments.simulation`: the world's step and
observation plus the batched agent step (inference, the social update, the readout, planning,
selection) and the recording of the trace, on one BLAS thread. Set-up (tables, draws) and the
final assembly of the trace table are outside the timed loop; the "run s" column gives the
whole :func:`~experiments.simulation.run_table` call, set-up and assembly included. Two paths:

* engine: the env's engine driven with arrays (``run_one(driver="engine")``);
* PettingZoo API: ``social_search_v0``'s ``ParallelEnv`` with per-agent dicts, the agents as a
  policy object (``driver="pettingzoo"``); both give identical traces (tests/test_social_runner).

The baseline is the single-agent per-step loop (``social_affect.agent.agent_step`` on the
same 100-node model, one agent, no social channel).

Each configuration runs in a fresh subprocess, so its peak RSS (``getrusage`` ru_maxrss after
one whole run, trace table included; it counts the interpreter and imported libraries, about
130 MB) is its own.

The last line is the ``affective`` figure: the engine path at the largest count, theory of mind
off, with ``precision = "affective_charge"`` (two more ``q_pi · G`` recursions per agent-step,
:mod:`social_affect.precision`), beside the fixed-precision rate (target >= 50,000
agent-steps/s at 1,000 agents).

Then the memory line (issue 18): 100,000 agents on a 100x100 grid (radius 1, T = 10, spread
starts). It gives the whole run's estimate from ``experiments.sections.run_bytes`` (and the
refusal, when the run would not fit) and the env engine alone over T steps (positions, the
per-node who-sees-whom lists, the labels seen; random moves and labels), with its peak RSS,
in a process of its own (``--skip-crowd`` leaves it out).

Run: ``python benchmarks/agents.py [--agents 1 10 100 1000] [--seconds 2] [--skip-crowd]``
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

GRID = {"rows": 10, "cols": 10}
STEPS = 30


TOM = ("off", "like_me", "tracked")
"""The theory-of-mind columns: off, or on with ``tom_model`` like_me or tracked."""


def experiment(count: int, tom: str, steps: int = STEPS, precision: str = "fixed"):
    """The benchmark's experiment, resolved (``tom`` one of :data:`TOM`; ``precision`` the
    agents' precision setting)."""
    from experiments.experiment import experiment_from_dict

    data = {
        "world": {
            "graph": "grid",
            "graph_params": dict(GRID),
            "start": "spread",
            "object": "random",
            "observe_others": "radius",
            "radius": 1,
            "observe_locations": True,
            "steps": steps,
        },
        "agents": {
            "count": count,
            "horizon": 4,
            "display": "honest",
            "tom": tom != "off",
            "precision": precision,
        },
    }
    if tom != "off":
        data["agents"]["tom_model"] = tom
    return experiment_from_dict(data, "bench").resolve("default")


def _engine_loop(resolved, seed: int) -> tuple[float, int]:
    from experiments.simulation import SocialPolicy, drive_engine

    policy = SocialPolicy(resolved, seed)
    start = time.perf_counter()
    drive_engine(policy)
    return time.perf_counter() - start, resolved.world.steps * resolved.num_agents


def _pettingzoo_loop(resolved, seed: int) -> tuple[float, int]:
    from envs import social_search_v0
    from experiments.simulation import SocialPolicy, drive_pettingzoo

    env = social_search_v0.parallel_env(config=resolved.env_config)
    policy = SocialPolicy(resolved, seed)
    start = time.perf_counter()
    drive_pettingzoo(policy, env)
    return time.perf_counter() - start, resolved.world.steps * resolved.num_agents


def _baseline_loop(seed: int) -> tuple[float, int]:
    from social_affect.agent import agent_step, next_prior
    from social_affect.scenarios import search_model
    from social_affect.seeding import agent_rng
    from social_affect.spec import AgentSpec
    from social_affect.worlds import grid_world, move_targets

    world = grid_world(**GRID)
    object_node = 55
    settings = AgentSpec(horizon=4)
    model = search_model(world, settings)
    moves = move_targets(world.adjacency)
    rng = agent_rng(seed, 0)
    node, prior = 0, model.D
    start = time.perf_counter()
    for _ in range(STEPS):
        visible = node == object_node
        step = agent_step(model, settings, prior, (node, 0 if visible else 1), rng)
        prior = next_prior(model, step.qs, step.action)
        node = int(moves[node, step.action])
    return time.perf_counter() - start, STEPS


def worker(path: str, agents: int, tom: str, seconds: float) -> dict:
    """Measure one configuration in this process (a fresh subprocess per configuration).

    First one whole run (set-up, loop, trace assembly): its duration and the process's peak
    RSS after it, which is what one run of this configuration needs. Then the timed loops,
    repeated over seeds for at least ``seconds`` (their RSS is not reported: a long-lived
    process's peak also reflects allocator fragmentation over many runs).
    """
    from threadpoolctl import threadpool_limits

    from experiments.simulation import run_table

    with threadpool_limits(limits=1, user_api="blas"):
        run_seconds = None
        if path == "baseline":
            resolved = None
            _baseline_loop(0)  # warm-up run, not counted
        else:
            resolved = experiment(agents, tom, precision=AFFECTIVE.get(path, "fixed"))
            start = time.perf_counter()
            run_table(resolved, 0, driver="engine" if path in AFFECTIVE else path)
            run_seconds = time.perf_counter() - start
        peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
        elapsed = work = runs = 0
        seed = 1
        while runs == 0 or elapsed < seconds:
            if resolved is None:
                dt, done = _baseline_loop(seed)
            elif path == "engine" or path in AFFECTIVE:
                dt, done = _engine_loop(resolved, seed)
            else:
                dt, done = _pettingzoo_loop(resolved, seed)
            elapsed += dt
            work += done
            runs += 1
            seed += 1
    return {
        "rate": work / elapsed,
        "runs": runs,
        "run_seconds": run_seconds,
        "peak_mb": peak_kb / 1024.0,
    }


def measure(path: str, agents: int, tom: str, seconds: float) -> dict:
    """One configuration in a fresh Python process (so its peak RSS is its own)."""
    command = [
        sys.executable,
        __file__,
        "--worker",
        path,
        str(agents),
        tom,
        str(seconds),
    ]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _n(value: float) -> str:
    return f"{value:,.0f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[1, 10, 100, 1000])
    parser.add_argument(
        "--seconds", type=float, default=2.0, help="minimum timed loop time per configuration"
    )
    parser.add_argument(
        "--skip-pettingzoo", action="store_true", help="measure the engine path only"
    )
    parser.add_argument("--worker", nargs=4, metavar=("PATH", "AGENTS", "TOM", "SECONDS"))
    parser.add_argument("--crowd-worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument(
        "--skip-crowd", action="store_true", help="leave out the 100,000-agent memory line"
    )
    args = parser.parse_args()
    if args.crowd_worker:
        print(json.dumps(crowd_worker()))
        return
    if args.worker:
        path, agents, tom, seconds = args.worker
        if tom not in TOM:
            parser.error(f"TOM must be one of {', '.join(TOM)}, got {tom!r}")
        print(json.dumps(worker(path, int(agents), tom, float(seconds))))
        return

    print(
        f"10x10 grid (100 nodes), H = 4, displays + locations on, radius 1, agent i at node "
        f"i mod 100, T = {STEPS}; one BLAS thread; each configuration in its own process"
    )
    base = measure("baseline", 1, "off", args.seconds)
    print(
        f"baseline, single-agent agent_step loop: {_n(base['rate'])} agent-steps/s "
        f"(peak RSS {_n(base['peak_mb'])} MB)"
    )
    print()
    header = (
        f"{'agents':>6} {'tom':>8} {'engine steps/s':>15} {'run s':>7} {'RSS MB':>7} "
        f"{'PettingZoo steps/s':>19} {'run s':>7} {'RSS MB':>7}"
    )
    print(header)
    results: dict[tuple[int, str], dict] = {}
    for agents in args.agents:
        for tom in TOM:
            engine = measure("engine", agents, tom, args.seconds)
            results[agents, tom] = engine
            line = (
                f"{agents:>6,} {tom:>8} {_n(engine['rate']):>15} "
                f"{engine['run_seconds']:>7.2f} {_n(engine['peak_mb']):>7}"
            )
            if not args.skip_pettingzoo:
                pz = measure("pettingzoo", agents, tom, args.seconds)
                line += f" {_n(pz['rate']):>19} {pz['run_seconds']:>7.2f} {_n(pz['peak_mb']):>7}"
            print(line, flush=True)
    biggest = max(args.agents)
    rates = {tom: results[biggest, tom]["rate"] for tom in TOM}
    peak = max(results[biggest, tom]["peak_mb"] for tom in TOM)
    print()
    print(
        f"agent-steps/s at {biggest} agents: tom off {_n(rates['off'])}, "
        f"tom like_me {_n(rates['like_me'])}, tom tracked {_n(rates['tracked'])}; "
        f"peak RSS {_n(peak)} MB"
    )
    affective_line(biggest, args.seconds, results[biggest, "off"])
    if not args.skip_crowd:
        crowd_line()


# the `affective` figure: the engine path with precision = "affective_charge" (issue 15)
AFFECTIVE = {"affective": "affective_charge"}
AFFECTIVE_TARGET = 50_000


def affective_line(agents: int, seconds: float, fixed: dict) -> None:
    """Print the engine path's rate with affective-charge precision beside the fixed one's."""
    affective = measure("affective", agents, "off", seconds)
    print(
        f'affective (precision = "affective_charge", tom off) at {agents} agents: '
        f"{_n(affective['rate'])} agent-steps/s (target {_n(AFFECTIVE_TARGET)}; fixed "
        f"{_n(fixed['rate'])}, ratio {affective['rate'] / fixed['rate']:.2f}); "
        f"peak RSS {_n(affective['peak_mb'])} MB"
    )


# the memory line: 100,000 agents on a 100 x 100 grid, radius 1, T = 10 (issue 18)
CROWD_AGENTS, CROWD_SIDE, CROWD_STEPS = 100_000, 100, 10


def crowd_worker() -> dict:
    """The 100,000-agent world in this process: the run's estimate (or refusal), then the
    env's engine alone for T steps (positions, who sees whom, labels seen; random moves and
    labels), and the process's peak RSS after it."""
    import numpy as np

    from envs.social_search import SocialSearchConfig, initial_state, seen_pairs, step_world
    from experiments.experiment import experiment_from_dict

    world = {
        "graph": "grid",
        "graph_params": {"rows": CROWD_SIDE, "cols": CROWD_SIDE},
        "start": "spread",
        "observe_others": "radius",
        "radius": 1,
        "steps": CROWD_STEPS,
    }
    try:
        experiment_from_dict({"world": world, "agents": {"count": CROWD_AGENTS}}, "crowd")
        refused = None
    except ValueError as error:
        refused = str(error)
    config = SocialSearchConfig(
        graph="grid",
        graph_params={"rows": CROWD_SIDE, "cols": CROWD_SIDE},
        num_agents=CROWD_AGENTS,
        start_nodes="spread",
        object_nodes=None,
        observe_others="radius",
        radius=1,
        displays=True,
        observe_locations=True,
    )
    rng = np.random.default_rng(0)
    state = initial_state(config, rng)
    pairs = 0
    start = time.perf_counter()
    for _ in range(CROWD_STEPS):
        view = seen_pairs(config, state).labelled()
        pairs += len(view)
        moves = rng.integers(config.num_nodes, size=CROWD_AGENTS)
        state, _ = step_world(config, state, moves, rng.integers(8, size=CROWD_AGENTS))
    seconds = time.perf_counter() - start
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"refused": refused, "seconds": seconds, "pairs": pairs, "peak_mb": peak_kb / 1024}


def crowd_line() -> None:
    """Print the 100,000-agent line (its own process, so the peak RSS is its own)."""
    done = subprocess.run(
        [sys.executable, __file__, "--crowd-worker"], capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise RuntimeError(f"the crowd worker failed:\n{done.stderr}")
    crowd = json.loads(done.stdout.strip().splitlines()[-1])
    print(
        f"{CROWD_AGENTS:,} agents, {CROWD_SIDE}x{CROWD_SIDE} grid, radius 1, T = {CROWD_STEPS}: "
        f"env engine (who sees whom, {crowd['pairs'] / CROWD_STEPS:,.0f} labelled pairs a step) "
        f"{CROWD_AGENTS * CROWD_STEPS / crowd['seconds']:,.0f} agent-steps/s, peak RSS "
        f"{_n(crowd['peak_mb'])} MB (target < 4,096 MB for the whole run); whole run: "
        + (crowd["refused"] if crowd["refused"] else "accepted")
    )


if __name__ == "__main__":
    main()
