"""``social-affect run crowd --seeds 10`` end to end, beside the engine path, in one run.

Three figures, each configuration in a fresh process, taken one after the other:

* engine: agent-steps/s of the engine driver alone (``drive_engine`` of
  :mod:`experiments.simulation`: the env's step and the batched agent step, one BLAS thread)
  over the command's seeds on the ``crowd`` preset (1,000 agents on a 10x10 grid, T = 30),
  set-up (tables, draws) and the trace's assembly outside the timing, as
  ``benchmarks/agents.py`` times it;
* end to end: trace rows written per second of wall time of the whole command,
  ``python -m experiments.cli run crowd --seeds 10 --out DIR`` as a user runs it (the
  interpreter's start and imports, the experiment's checks, the runs, the trace columns, the
  Parquet file, the summary, provenance); a row is one agent-step, so the two rates compare;
* warm: the same command called in a process that has imported everything already
  (``experiments.cli.main``), i.e. end to end less the interpreter's start and imports.

Beside the wall-time rates it prints both per CPU second (the command's user + system time,
its Parquet writer thread included; the engine's process time), which a machine shared with
other jobs disturbs less: the wall-time ratio can then move by a factor of two between rounds.

The ``end to end`` line gives the median of ``--repeats`` rounds (each round measures all
three) and every round's figures; the target is end to end >= 50% of the engine.

Run alone: ``python benchmarks/end_to_end.py [--seeds 10] [--repeats 3]``; ``benchmarks/agents.py``
prints the line at its end (one round).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PRESET = "crowd"
SEEDS = 10
TARGET = 0.5
"""End to end should write at least this share of the engine's agent-steps/s."""


def _command(seeds: int, out: Path) -> list[str]:
    return ["run", PRESET, "--seeds", str(seeds), "--out", str(out), "--force"]


def engine_worker(seeds: int) -> dict:
    """The engine driver over seeds 0..seeds-1 of the preset (in this process)."""
    from threadpoolctl import threadpool_limits

    from experiments.experiment import load_experiment
    from experiments.simulation import SocialPolicy, drive_engine

    resolved = load_experiment(PRESET).resolve("default")
    elapsed = cpu = 0.0
    with threadpool_limits(limits=1, user_api="blas"):
        for seed in range(seeds):
            policy = SocialPolicy(resolved, seed)
            start, start_cpu = time.perf_counter(), time.process_time()
            drive_engine(policy)
            elapsed += time.perf_counter() - start
            cpu += time.process_time() - start_cpu
    steps = seeds * resolved.world.steps * resolved.num_agents
    return {"rate": steps / elapsed, "cpu_rate": steps / cpu, "agent_steps": steps}


def warm_worker(seeds: int, out: str) -> dict:
    """The command in this process, its modules imported before the clock starts."""
    import experiments.run_command  # noqa: F401  (imported before timing, on purpose)
    import social_affect.metrics  # noqa: F401
    from experiments.cli import main

    start = time.perf_counter()
    status = main(_command(seeds, Path(out)))
    seconds = time.perf_counter() - start
    if status != 0:
        raise RuntimeError(f"social-affect {' '.join(_command(seeds, Path(out)))}: exit {status}")
    return {"seconds": seconds}


def _worker(kind: str, seeds: int, out: Path) -> dict:
    command = [sys.executable, __file__, "--worker", kind, str(seeds), str(out)]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _children_cpu() -> float:
    """User + system CPU seconds of this process's finished children (every thread)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _rows(out: Path) -> int:
    import pyarrow.parquet as pq

    return pq.ParquetFile(out / "traces.parquet").metadata.num_rows


def measure(seeds: int = SEEDS) -> dict:
    """One round: the engine, the command end to end, the command warm (fresh processes)."""
    with tempfile.TemporaryDirectory(prefix="end_to_end-") as tmp:
        out = Path(tmp) / PRESET
        engine = _worker("engine", seeds, out)
        command = [sys.executable, "-m", "experiments.cli", *_command(seeds, out)]
        start, before = time.perf_counter(), _children_cpu()
        # run from the temporary folder: ``-m`` puts the working folder first on sys.path,
        # and the package must come from where this interpreter imports it (PYTHONPATH)
        subprocess.run(command, capture_output=True, text=True, check=True, cwd=tmp)
        cold, cold_cpu = time.perf_counter() - start, _children_cpu() - before
        rows = _rows(out)
        warm = _worker("warm", seeds, out)["seconds"]
    if rows != engine["agent_steps"]:
        raise RuntimeError(f"the command wrote {rows} rows for {engine['agent_steps']} steps")
    return {
        "engine": engine["rate"],
        "end_to_end": rows / cold,
        "warm": rows / warm,
        "engine_cpu": engine["cpu_rate"],
        "end_to_end_cpu": rows / cold_cpu,
        "rows": rows,
        "seconds": cold,
    }


def end_to_end_line(seeds: int = SEEDS, repeats: int = 1) -> list[dict]:
    """Print the ``end to end`` line (median over ``repeats`` rounds); returns the rounds."""
    rounds = [measure(seeds) for _ in range(repeats)]
    e2e = statistics.median(r["end_to_end"] for r in rounds)
    engine = statistics.median(r["engine"] for r in rounds)
    warm = statistics.median(r["warm"] for r in rounds)
    each = "; ".join(
        f"{r['end_to_end']:,.0f} / {r['engine']:,.0f} / {r['warm']:,.0f} "
        f"({r['end_to_end'] / r['engine']:.2f})"
        for r in rounds
    )
    print(
        f"end to end: {e2e:,.0f} rows/s (engine {engine:,.0f} agent-steps/s) — "
        f"`social-affect run {PRESET} --seeds {seeds}`, {rounds[0]['rows']:,} rows in "
        f"{statistics.median(r['seconds'] for r in rounds):.1f} s wall; ratio "
        f"{e2e / engine:.2f} (target >= {TARGET:.2f}); warm, without the interpreter's start "
        f"and imports, {warm:,.0f} rows/s ({warm / engine:.2f})",
        flush=True,
    )
    cpu = statistics.median(r["end_to_end_cpu"] / r["engine_cpu"] for r in rounds)
    print(
        f"  per CPU second (every thread, less sensitive to a loaded machine): end to end "
        f"{statistics.median(r['end_to_end_cpu'] for r in rounds):,.0f} rows, engine "
        f"{statistics.median(r['engine_cpu'] for r in rounds):,.0f} agent-steps; ratio {cpu:.2f}"
    )
    if repeats > 1:
        print(f"  rounds (end to end / engine / warm rows/s, ratio): {each}")
    return rounds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=SEEDS, help="seeds of the command")
    parser.add_argument("--repeats", type=int, default=1, help="rounds (the line's median)")
    parser.add_argument("--worker", nargs=3, metavar=("KIND", "SEEDS", "OUT"))
    args = parser.parse_args()
    if args.worker:
        kind, seeds, out = args.worker
        if kind not in ("engine", "warm"):
            parser.error(f"KIND must be engine or warm, got {kind!r}")
        result = engine_worker(int(seeds)) if kind == "engine" else warm_worker(int(seeds), out)
        print(json.dumps(result))
        return
    if args.seeds < 1 or args.repeats < 1:
        parser.error("--seeds and --repeats must be >= 1")
    end_to_end_line(args.seeds, args.repeats)


if __name__ == "__main__":
    main()
