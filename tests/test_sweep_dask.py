"""Sweeps on a real dask.distributed cluster: a scheduler and two worker processes on loopback.

The same tasks as on the local pool give the same part files byte for byte; a worker killed
mid-sweep loses and duplicates nothing; an interrupted sweep reruns to the same result; bad
sweep files fail before anything reaches the cluster.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections import Counter
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
from interrupts import interruptible

distributed = pytest.importorskip("distributed")  # the 'dist' and 'test' extras install it

from experiments.cli import main  # noqa: E402
from experiments.sweep import (  # noqa: E402
    load_sweep,
    run_sweep,
    run_task,
    summarise,
    write_summary,
)

TINY_EXPERIMENT = """
name = "tiny"
[world]
graph = "paper"
start = 0
object = 5
steps = 6
[agents]
count = 2
horizon = 2
[conditions.plain]
[conditions.tom_contagion]
"agents.tom" = true
"agents.contagion" = 0.5
"""

GRID_SWEEP = """
experiment = "empathy_grid"
conditions = ["tom_contagion"]
seeds = 6
[grid]
"agents.count" = [2, 4]
"world.steps" = 30
"""
"""Runs of ~0.1 s each: long enough to kill a worker or interrupt the client mid-sweep."""


@pytest.fixture(scope="module")
def cluster():
    """A scheduler and two single-threaded worker processes (each under a nanny)."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
        ) as local,
        Client(local) as client,
    ):
        yield local, client


def write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def tiny_sweep(folder: Path) -> Path:
    write(folder / "tiny.toml", TINY_EXPERIMENT)
    return write(
        folder / "tiny_sweep.toml",
        """
        experiment = "tiny.toml"
        seeds = 3
        [grid]
        "agents.count" = [2, 3]
        "agents.contagion" = [0.0, 1.0]
        """,
    )


def parts(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "parts").iterdir())}


def log_records(out: Path, event: str) -> list[dict]:
    lines = (out / "log.jsonl").read_text().splitlines()
    return [r for r in map(json.loads, lines) if r["event"] == event]


def test_dask_gives_the_local_pools_parts_byte_for_byte(tmp_path, cluster, capsys):
    local, client = cluster
    sweep = tiny_sweep(tmp_path)
    pool_out, dask_out = tmp_path / "pool", tmp_path / "dask"
    assert main(["sweep", str(sweep), "--workers", "2", "--out", str(pool_out)]) == 0
    address = local.scheduler_address
    assert main(["sweep", str(sweep), "--scheduler", address, "--out", str(dask_out)]) == 0
    assert "the Dask cluster at tcp://127.0.0.1" in capsys.readouterr().out
    assert len(parts(dask_out)) == 4 * 2 * 3
    assert parts(dask_out) == parts(pool_out)
    for name in ("sweep.json", "summary.csv", "summary.md"):
        assert (dask_out / name).read_bytes() == (pool_out / name).read_bytes(), name
    # where each task ran is in the log, not the parts: the Dask workers' processes
    worker_pids = set(client.run(os.getpid).values())
    ran_on = {r["pid"] for r in log_records(dask_out, "task")}
    assert ran_on <= worker_pids and ran_on.isdisjoint({os.getpid()})
    assert log_records(dask_out, "start")[0]["executor"] == "dask"
    provenance = json.loads((dask_out / "provenance.json").read_text())
    assert provenance["run_with"] == {"executor": "dask", "scheduler": address, "workers": 2}


def most_processed(dask_scheduler, since: float) -> int:
    """The most times one sweep task went to a worker (its scheduler's transition log)."""
    counts = Counter(
        entry.key
        for entry in dask_scheduler.transition_log
        if entry.finish == "processing"
        and entry.timestamp >= since
        and str(entry.key).startswith("run_task-")
    )
    return max(counts.values(), default=0)


def test_a_worker_killed_mid_sweep_loses_and_duplicates_nothing(tmp_path, cluster):
    local, client = cluster
    sweep = load_sweep(write(tmp_path / "grid_sweep.toml", GRID_SWEEP))
    out, reference = tmp_path / "dask", tmp_path / "pool"
    outcome: dict = {}

    def sweep_in_background():
        try:
            outcome["result"] = run_sweep(
                sweep, out, scheduler=local.scheduler_address, progress=False, echo=lambda s: None
            )
        except BaseException as error:  # pragma: no cover - reported by the assertions below
            outcome["error"] = error

    started = time.time()
    runner = threading.Thread(target=sweep_in_background)
    runner.start()
    deadline = time.monotonic() + 60
    victim = None
    while victim is None:
        assert runner.is_alive() and time.monotonic() < deadline, outcome
        done = len(list((out / "parts").glob("*.parquet"))) if (out / "parts").is_dir() else 0
        busy = {address: keys for address, keys in client.processing().items() if keys}
        if done >= 1 and busy:
            victim, in_flight = next(iter(busy.items()))
        else:
            time.sleep(0.005)
    pid = client.run(os.getpid, workers=[victim])[victim]
    os.kill(pid, signal.SIGKILL)  # mid-task: its nanny starts a new worker process
    runner.join(timeout=120)
    assert not runner.is_alive() and "error" not in outcome, outcome
    result = outcome["result"]
    assert result.failures == () and result.ran == 12
    assert pid not in set(client.run(os.getpid).values())  # the killed process is gone
    assert in_flight  # it held tasks (running or queued on it) when it died
    assert client.run_on_scheduler(most_processed, since=started) >= 2  # so one ran again

    run_sweep(sweep, reference, workers=2, progress=False, echo=lambda s: None)
    assert parts(out) == parts(reference)  # every part, each written whole
    rows = pd.concat([pq.read_table(p).to_pandas() for p in sorted((out / "parts").iterdir())])
    assert not rows.duplicated(["run_id", "agent", "t"]).any()
    expected = sum(pq.read_metadata(p).num_rows for p in (reference / "parts").iterdir())
    assert len(rows) == expected
    assert sorted(r["part"] for r in log_records(out, "task")) == sorted(
        p.stem for p in (reference / "parts").iterdir()
    )  # one record per task: the killed task's result never arrived, its rerun did


def test_an_interrupted_dask_sweep_reruns_to_the_same_result(tmp_path, cluster):
    local, _ = cluster
    sweep = write(tmp_path / "grid_sweep.toml", GRID_SWEEP)
    out = tmp_path / "dask"
    command = [sys.executable, "-m", "experiments.cli", "sweep", str(sweep), "--out", str(out)]
    command += ["--scheduler", local.scheduler_address]
    process = subprocess.Popen(
        interruptible(command), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 60
    while not (out / "parts").is_dir() or not list((out / "parts").glob("*.parquet")):
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.005)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    finished = len(list((out / "parts").glob("*.parquet")))
    assert finished < 12, "the interrupt came after the sweep had finished"
    assert log_records(out, "end")[-1]["status"] == "interrupted"

    rerun = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert "done earlier" in rerun.stdout
    reference = tmp_path / "reference"
    (reference / "parts").mkdir(parents=True)
    resolved = load_sweep(sweep)
    for task in resolved.tasks():  # the same worker function, in this process
        assert run_task(task, str(reference / "parts"))["status"] == "ok"
    assert parts(out) == parts(reference)
    write_summary(summarise(resolved, reference), reference, resolved)
    assert (out / "summary.csv").read_bytes() == (reference / "summary.csv").read_bytes()


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        ('"agents.colour" = [1, 2]', "unknown key 'agents.colour'"),
        ('"agents.count" = []', "grid.agents.count is an empty list"),
        ('"agents.count" = ["two"]', 'agents.count = "two" is not allowed'),
        ('"agents.contagion" = [0.5, 2.0]', "agents.contagion = 2.0 is not allowed"),
    ],
)
def test_bad_sweep_files_fail_before_anything_reaches_the_cluster(
    tmp_path, cluster, capsys, grid, message
):
    local, client = cluster
    tiny_sweep(tmp_path)
    path = write(tmp_path / "bad.toml", f'experiment = "tiny.toml"\nseeds = 2\n[grid]\n{grid}\n')
    before = client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.task_groups))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--scheduler", local.scheduler_address, "--out", str(out)])
    assert message in capsys.readouterr().err
    assert not out.exists()
    after = client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.task_groups))
    assert after == before


def test_a_scheduler_file_finds_the_cluster(tmp_path, cluster):
    """The JSON file ``dask scheduler --scheduler-file`` writes, as batch jobs use."""
    local, _ = cluster
    sweep = tiny_sweep(tmp_path)
    scheduler_file = tmp_path / "scheduler.json"
    scheduler_file.write_text(json.dumps({"address": local.scheduler_address}))
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--scheduler", str(scheduler_file), "--out", str(out)]) == 0
    assert len(list((out / "parts").iterdir())) == 24
    missing = str(tmp_path / "nope.json")
    assert main(["sweep", str(sweep), "--scheduler", missing, "--out", str(tmp_path / "x")]) == 2


def test_an_unreachable_scheduler_is_a_usage_error(tmp_path, capsys, monkeypatch):
    import dask

    tiny_sweep(tmp_path)
    out = tmp_path / "out"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        sweep = str(tmp_path / "tiny_sweep.toml")
        code = main(["sweep", sweep, "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)])
    assert code == 2
    assert "cannot reach a Dask scheduler at 'tcp://127.0.0.1:9'" in capsys.readouterr().err
    assert not out.exists()
