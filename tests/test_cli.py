"""The social-affect command line."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from experiments.cli import main


def test_paper_command_writes_its_outputs(tmp_path, capsys):
    assert main(["paper", "--seeds", "1", "--horizon", "3", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "report.md").is_file()
    assert "planning horizon 3" in (tmp_path / "report.md").read_text()
    assert "report.md" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--seeds", "0"], "seeds must be an integer in 1..1000"),
        (["--horizon", "0"], "horizon must be an integer in 1..100"),
    ],
)
def test_bad_arguments_exit_with_a_clear_message(tmp_path, capsys, args, message):
    assert main(["paper", *args, "--out", str(tmp_path / "x")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_unknown_command_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["dance"])
    assert exit_info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("social-affect") is None, reason="console script not installed")
def test_console_script_is_installed():
    result = subprocess.run(
        ["social-affect", "paper", "--help"], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0
    assert "--seeds" in result.stdout


def test_paper_defaults_are_those_the_issue_names():
    from experiments.cli import _parser

    args = _parser().parse_args(["paper"])
    assert (args.seeds, args.horizon, args.out) == (10, 4, "outputs/paper")


def test_bad_output_folders_fail_before_any_run(tmp_path, capsys, monkeypatch):
    from experiments import paper

    def refuse(*args, **kwargs):
        raise AssertionError("runs started before the output folder was checked")

    monkeypatch.setattr(paper, "run_all", refuse)
    clash = tmp_path / "file"
    clash.write_text("x")
    assert main(["paper", "--out", str(clash)]) == 2
    assert "--out: output folder" in capsys.readouterr().err
    assert main(["paper", "--out", str(clash / "below")]) == 2
    assert "cannot create output folder" in capsys.readouterr().err
