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
        (["--seeds", "0"], "seeds must be an integer >= 1"),
        (["--horizon", "0"], "horizon must be an integer >= 1"),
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
