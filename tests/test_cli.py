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
    with pytest.raises(SystemExit) as exit_info:
        main(["dance"])
    assert exit_info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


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
