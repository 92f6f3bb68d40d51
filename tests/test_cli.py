"""The social-affect command line: arguments, output folders, --version and Ctrl-C."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from interrupts import interruptible

from experiments.cli import INTERRUPTED, main

ROOT = Path(__file__).resolve().parent.parent
OLD_RUN = {
    "provenance.json": json.dumps({"package": "social-affect", "command": "paper"}),
    "report.md": "the old report\n",
    "traces.parquet": "old traces",
    "paper_s1_circumplex.png": "old figure",
}


def _program() -> list[str]:
    """The installed console script if there is one, else the module run as a program."""
    script = shutil.which("social-affect")
    return [script] if script else [sys.executable, "-m", "experiments.cli"]


def test_paper_command_writes_its_outputs(tmp_path, capsys, monkeypatch):
    from experiments import paper

    monkeypatch.setattr(paper, "write_figures", lambda traces, out: [])  # tested in test_paper
    out = tmp_path / "out"
    assert main(["paper", "--seeds", "1", "--horizon", "3", "--out", str(out)]) == 0
    assert "planning horizon 3" in (out / "report.md").read_text()
    assert "Seeds 0..0 (1 seed), " in (out / "report.md").read_text()
    assert json.loads((out / "provenance.json").read_text())["horizon"] == 3
    printed = capsys.readouterr().out
    assert "report.md" in printed and "wrote 3 files" in printed
    assert main(["paper", "--seeds", "1", "--horizon", "2", "--out", str(out)]) == 0  # rerun
    assert "planning horizon 2" in (out / "report.md").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--seeds", "0"], "seeds must be an integer in 1..1000"),
        (["--seeds", "100000000000"], "seeds must be an integer in 1..1000"),
        (["--horizon", "0"], "horizon must be an integer in 1..100"),
        (["--horizon", "100000"], "horizon must be an integer in 1..100"),
    ],
)
def test_bad_arguments_exit_with_a_clear_message(tmp_path, capsys, args, message):
    assert main(["paper", *args, "--out", str(tmp_path / "x")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(("out", "message"), [("", "non-empty path"), ("/", "refusing")])
def test_empty_and_root_output_folders_exit_2(capsys, out, message, monkeypatch):
    from experiments import paper

    monkeypatch.setattr(paper, "run_all", _refuse)
    assert main(["paper", "--seeds", "1", "--out", out, "--force"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("social-affect paper: error: --out:") and message in err


def test_a_foreign_folder_needs_force(tmp_path, capsys, monkeypatch):
    from experiments import paper

    monkeypatch.setattr(paper, "run_all", _refuse)
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["paper", "--seeds", "1", "--out", str(tmp_path)]) == 2
    assert "--force" in capsys.readouterr().err


def test_unknown_command_is_an_argparse_error(capsys):
    assert main(["dance"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("social-affect: error: command: invalid choice: 'dance'"), err
    assert err.count("\n") == 1, err


@pytest.mark.parametrize(
    ("args", "line"),
    [
        (
            ["run", "empathy", "--seeds", "two"],
            "social-affect run: error: --seeds: invalid int value: 'two' "
            "(see social-affect run --help)",
        ),
        (
            ["paper", "--horizon=4.5"],
            "social-affect paper: error: --horizon: invalid int value: '4.5' "
            "(see social-affect paper --help)",
        ),
        (
            ["run"],
            "social-affect run: error: the following arguments are required: PRESET_OR_FILE "
            "(see social-affect run --help)",
        ),
        (
            ["sweep", "contagion_sweep", "--wrokers", "2"],
            "social-affect: error: unrecognized arguments: --wrokers 2 (see social-affect --help)",
        ),
        (
            [],
            "social-affect: error: the following arguments are required: command "
            "(see social-affect --help)",
        ),
    ],
)
def test_every_argument_error_is_one_line_and_exit_2(capsys, args, line):
    assert main(args) == 2
    captured = capsys.readouterr()
    assert captured.err == line + "\n" and captured.out == ""


def test_an_argument_error_from_the_program_is_one_line_and_exit_2():
    result = subprocess.run(
        [*_program(), "run", "empathy", "--seeds", "two"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        "social-affect run: error: --seeds: invalid int value: 'two' (see social-affect run --help)"
    ]


def test_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"social-affect {version('social-affect')}"


def test_console_script_is_installed():
    # .ci/run sets SOCIAL_AFFECT_CI: there the script must exist (a missing one fails);
    # elsewhere (a source tree never installed) there is nothing to test
    script = shutil.which("social-affect")
    if script is None and not os.environ.get("SOCIAL_AFFECT_CI"):
        pytest.skip("console script not installed (and not under .ci/run)")
    assert script is not None, "the social-affect console script is not on PATH"
    result = subprocess.run([script, "paper", "--help"], capture_output=True, text=True)
    assert result.returncode == 0
    assert "--seeds" in result.stdout


def test_paper_defaults_are_those_the_issue_names():
    from experiments.cli import _parser

    args = _parser().parse_args(["paper"])
    assert (args.seeds, args.horizon, args.out, args.force) == (10, 4, "outputs/paper", False)


def _refuse(*args, **kwargs):
    raise AssertionError("runs started before the output folder was checked")


def test_bad_output_folders_fail_before_any_run(tmp_path, capsys, monkeypatch):
    from experiments import paper

    monkeypatch.setattr(paper, "run_all", _refuse)
    clash = tmp_path / "file"
    clash.write_text("x")
    assert main(["paper", "--out", str(clash)]) == 2
    assert "--out: output folder" in capsys.readouterr().err
    assert main(["paper", "--out", str(clash / "below")]) == 2
    assert "cannot create output folder" in capsys.readouterr().err


# --- Ctrl-C -------------------------------------------------------------------------------


def test_the_cli_module_imports_only_the_standard_library():
    code = (
        "import sys, experiments.cli; "
        "heavy = {'numpy', 'pandas', 'matplotlib', 'pyarrow', 'networkx', 'pettingzoo'}; "
        "print(sorted(heavy & set(sys.modules)))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert result.stdout.strip() == "[]"


def test_ctrl_c_before_the_guard_is_one_line_and_130():
    # run as the program, the handler is up from the module's first lines: a Ctrl-C while
    # the rest of the CLI imports exits at once
    code = (
        "import os, signal, sys; sys.argv[0] = 'social-affect'; import experiments.cli; "
        "os.kill(os.getpid(), signal.SIGINT); import time; time.sleep(5); print('not reached')"
    )
    result = subprocess.run(
        interruptible([sys.executable, "-c", code]), capture_output=True, text=True, cwd=ROOT
    )
    assert (result.returncode, result.stderr, result.stdout) == (130, INTERRUPTED + "\n", "")


def _numpy_loaded(pid: int) -> bool:
    try:
        return "_multiarray_umath" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.exists() else {}


# Moments after the command's heavy imports began (numpy mapped into the process): during
# the imports, the runs, the report and the figures.
MOMENTS = (0.0, 0.1, 0.3, 0.8, 1.5, 2.5)


def test_ctrl_c_at_any_moment_prints_one_line_exits_130_and_keeps_the_old_run(tmp_path):
    have_proc = Path(f"/proc/{os.getpid()}/maps").exists()
    children = []
    for k, delay in enumerate(MOMENTS):
        out = tmp_path / f"run{k}" / "out"
        out.mkdir(parents=True)
        for name, text in OLD_RUN.items():
            (out / name).write_text(text)
        process = subprocess.Popen(
            interruptible([*_program(), "paper", "--seeds", "3", "--out", str(out)]),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=ROOT,
        )
        children.append((delay, process, out))
    started = {}
    deadline = time.monotonic() + 60
    while len(started) < len(children) and time.monotonic() < deadline:
        for _, process, _ in children:
            if process.pid not in started and (not have_proc or _numpy_loaded(process.pid)):
                started[process.pid] = time.monotonic() + (0.0 if have_proc else 0.5)
        time.sleep(0.002)
    for delay, process, _ in sorted(children, key=lambda c: c[0]):
        while time.monotonic() < started.get(process.pid, 0.0) + delay:
            time.sleep(0.002)
        process.send_signal(signal.SIGINT)
    interrupted = 0
    for delay, process, out in children:
        stdout, stderr = process.communicate(timeout=120)
        moment = f"SIGINT {delay} s after numpy loaded"
        if process.returncode == 0:  # finished before the signal: a complete new run
            assert len(_snapshot(out)) == 12, moment
            continue
        interrupted += 1
        assert (process.returncode, stderr) == (130, INTERRUPTED + "\n"), moment
        assert "Traceback" not in stdout, moment
        after = _snapshot(out)
        if after != {n: t.encode() for n, t in OLD_RUN.items()}:  # Ctrl-C during the swap
            assert len(after) == 12 and b"the old" not in after["report.md"], f"{moment}: mixed"
        assert sorted(p.name for p in out.parent.iterdir()) == ["out"], f"{moment}: leftovers"
    # a run takes seconds: had none been cut short, the signals did nothing (SIGINT ignored)
    assert interrupted, "no run was interrupted"


TINY_RUN = """
name = "tiny"
[world]
graph = "paper"
start = 0
object = 5
steps = 3
[agents]
count = 2
horizon = 2
"""


def test_run_with_one_seed_says_seed(tmp_path, capsys):
    experiment = tmp_path / "tiny.toml"
    experiment.write_text(TINY_RUN, encoding="utf-8")
    assert main(["run", str(experiment), "--seeds", "1", "--out", str(tmp_path / "out")]) == 0
    printed = capsys.readouterr().out
    assert "(1 condition x 1 seed) to" in printed, printed


def test_run_names_where_a_clash_came_from_first(tmp_path, capsys):
    experiment = tmp_path / "tiny.toml"
    experiment.write_text(
        TINY_RUN.replace("horizon = 2", "horizon = 2\ntom = true")
        + '[conditions.x]\n"world.observe_locations" = false\n',
        encoding="utf-8",
    )
    assert main(["run", str(experiment), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "error: " in err and not (tmp_path / "out").exists()
    assert "conditions.x: agents.tom = true needs world.observe_locations = true:" in err, err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["empathy", "--seeds", "100000000000"],
            "--seeds must be an integer in 1..100,000, got 100,000,000,000",
        ),
        (
            ["empathy", "--agents", "100000000"],
            "--agents (agents.count) = 100000000 is not allowed: expected an integer in 1..10000",
        ),
    ],
)
def test_run_refuses_huge_inputs_in_one_line_before_any_work(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["run", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("social-affect run: error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert not out.exists()


def test_run_refuses_a_file_with_huge_steps(tmp_path, capsys):
    experiment = tmp_path / "long.toml"
    experiment.write_text(TINY_RUN.replace("steps = 3", "steps = 100000000"), encoding="utf-8")
    assert main(["run", str(experiment), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "world.steps = 100000000 is not allowed: expected an integer in 1..100000" in err, err


def test_the_help_states_the_limits_the_code_enforces(capsys):
    from experiments.experiment import MAX_AGENTS
    from experiments.run_command import MAX_SEEDS

    with pytest.raises(SystemExit):
        main(["run", "--help"])
    shown = " ".join(capsys.readouterr().out.split())
    assert f"at most {MAX_SEEDS:,})" in shown and f"agents.count (1..{MAX_AGENTS:,})" in shown


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("horizon = 2", "horizon = 1000000000"), "agents.horizon = 1000000000 is not allowed: "),
        (
            ('graph = "paper"', 'graph = "ring"\ngraph_params = { n = 1000000 }'),
            "world.graph_params = { n = 1000000 }: a run on its 1,000,000 nodes needs about ",
        ),
    ],
)
def test_run_refuses_a_huge_horizon_or_graph_in_one_line(tmp_path, capsys, change, message):
    experiment = tmp_path / "huge.toml"
    experiment.write_text(TINY_RUN.replace(*change).replace("object = 5", "object = 0"))
    assert main(["run", str(experiment), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("social-affect run: error: " + message), err
    assert err.count("\n") == 1 and not (tmp_path / "out").exists()


def test_a_long_run_says_how_long_before_it_starts(tmp_path, capsys, monkeypatch):
    from experiments import run_command
    from experiments.experiment import load_experiment

    def no_runs(*args, **kwargs):
        raise RuntimeError("no run in this test")

    monkeypatch.setattr(run_command, "run_tables", no_runs)
    experiment = tmp_path / "long.toml"
    experiment.write_text(
        TINY_RUN.replace('graph = "paper"', 'graph = "ring"\ngraph_params = { n = 2000 }')
        .replace("steps = 3", "steps = 300")
        .replace("count = 2", "count = 50")
        .replace("horizon = 2", "horizon = 100")
    )
    with pytest.raises(RuntimeError, match="no run in this test"):
        main(["run", str(experiment), "--seeds", "3", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert err.startswith(
        "social-affect run: 3 runs, the longest 50 agents on 2,000 nodes at horizon 100 for "
        "300 steps: expect about "
    ), err
    # the presets are quick: no warning
    empathy = load_experiment("empathy")
    resolved = [empathy.resolve(c) for c in empathy.condition_names]
    assert run_command.long_run_warning(resolved, range(10)) is None


def test_estimated_time_grows_with_horizon_steps_agents_and_nodes():
    from experiments.experiment import experiment_from_dict
    from experiments.simulation import estimated_seconds

    def estimate(n=200, steps=30, count=5, horizon=4):
        data = {
            "world": {"graph": "ring", "graph_params": {"n": n}, "steps": steps, "object": 0},
            "agents": {"count": count, "horizon": horizon},
        }
        return estimated_seconds(experiment_from_dict(data, "x").resolve("default"))

    base = estimate()
    for bigger in (estimate(steps=60), estimate(count=10), estimate(horizon=8), estimate(n=400)):
        assert bigger > base
    # the planning part is linear in the horizon: H = 100 costs 25 x H = 4's, less overheads
    fixed = estimate(horizon=1) - (estimate(horizon=2) - estimate(horizon=1))
    assert estimate(horizon=100) - fixed == pytest.approx(25 * (base - fixed))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "sets none of [world], [agents] and [conditions]"),
        ('name = "x"\ndescription = "only a name"\n', "sets none of [world], [agents]"),
    ],
)
def test_an_empty_experiment_file_is_refused(tmp_path, capsys, text, message):
    experiment = tmp_path / "empty.toml"
    experiment.write_text(text)
    assert main(["run", str(experiment), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"social-affect run: error: {experiment} {message}"), err
    assert err.count("\n") == 1 and not (tmp_path / "out").exists()


def test_an_empty_world_table_runs_the_defaults_on_purpose(tmp_path, capsys):
    experiment = tmp_path / "defaults.toml"
    experiment.write_text("[world]\n")
    assert main(["run", str(experiment), "--seeds", "1", "--out", str(tmp_path / "out")]) == 0
    assert "(1 condition x 1 seed)" in capsys.readouterr().out


def test_a_file_name_that_is_no_name_gives_the_run_a_valid_one(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("my experiment (2).toml").write_text(TINY_RUN.replace('name = "tiny"', ""))
    assert main(["run", "my experiment (2).toml", "--seeds", "1"]) == 0
    assert "to outputs/my_experiment_2/" in capsys.readouterr().out
    traces = pd.read_parquet(tmp_path / "outputs" / "my_experiment_2" / "traces.parquet")
    assert set(traces["scenario"]) == {"my_experiment_2"}
    Path("---.toml").write_text(TINY_RUN.replace('name = "tiny"', ""))
    assert main(["run", "./---.toml", "--seeds", "1"]) == 2
    err = capsys.readouterr().err
    assert "the file name '---' has no letter or digit" in err and "add a name" in err, err
