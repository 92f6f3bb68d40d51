"""Output folders: checks before work, staging beside the folder, an all-or-nothing swap."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
from datetime import datetime, timedelta
from pathlib import Path

import pytest

from experiments import UsageError, outputs
from experiments.outputs import check_output_dir, made_by, provenance_header, staged_output

MARKER = {"package": "social-affect", "command": "paper"}


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _paper_run(folder: Path, report: str = "new", figures=("paper_s1_circumplex.png",)) -> None:
    with staged_output(folder, command="paper") as stage:
        (stage / "report.md").write_text(report)
        (stage / "traces.parquet").write_bytes(b"PAR1")
        for name in figures:
            (stage / name).write_bytes(b"png " + report.encode())
        (stage / "provenance.json").write_text(json.dumps(MARKER))


def _siblings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.parent.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("out", ["", "   "])
def test_an_empty_path_is_a_usage_error(out):
    with pytest.raises(UsageError, match="non-empty path"):
        check_output_dir(out, command="paper")


@pytest.mark.parametrize("out", ["/", "/tmp", "/home", "/usr/"])
def test_roots_and_top_level_folders_are_refused_even_with_force(out):
    with pytest.raises(UsageError, match="refusing"):
        check_output_dir(out, force=True, command="paper")


def test_the_home_folder_and_its_ancestors_are_refused(tmp_path, monkeypatch):
    home = tmp_path / "home" / "me"
    home.mkdir(parents=True)
    monkeypatch.setenv("HOME", str(home))
    for out in (home, home.parent, "~"):
        with pytest.raises(UsageError, match="home folder"):
            check_output_dir(out, force=True, command="paper")
    assert check_output_dir(home / "runs", command="paper") == (home / "runs").resolve()


def test_a_file_is_not_a_folder(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(UsageError, match="not a directory"):
        check_output_dir(tmp_path / "f", command="paper")
    with pytest.raises(UsageError, match="cannot create"):
        check_output_dir(tmp_path / "f" / "below", command="paper")


def test_unknown_commands_are_programming_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown command"):
        check_output_dir(tmp_path, command="dance")


def test_a_new_folder_gets_every_file_and_nothing_is_left_beside_it(tmp_path):
    out = tmp_path / "a" / "paper"
    _paper_run(out)
    assert sorted(os.listdir(out)) == [
        "paper_s1_circumplex.png",
        "provenance.json",
        "report.md",
        "traces.parquet",
    ]
    assert _siblings(out) == []
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~mask  # not mkdtemp's 0700


def test_a_foreign_folder_needs_force_and_keeps_its_other_files(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    (out / "paper_s9_circumplex.png").write_text("the user's own")
    before = _snapshot(out)
    with pytest.raises(UsageError, match="--force"):
        _paper_run(out)
    assert _snapshot(out) == before and _siblings(out) == []
    with staged_output(out, force=True, command="paper") as stage:
        (stage / "report.md").write_text("new")
    assert (out / "notes.txt").read_text() == "keep me"
    assert (out / "paper_s9_circumplex.png").read_text() == "the user's own"  # not ours to drop
    assert (out / "report.md").read_text() == "new"


def test_a_previous_run_is_replaced_whole_without_force(tmp_path):
    out = tmp_path / "paper"
    _paper_run(out, "old", figures=("paper_s1_circumplex.png", "paper_s6_circumplex.png"))
    (out / "notes.txt").write_text("the user's")
    _paper_run(out, "new")
    assert (out / "report.md").read_text() == "new"
    assert (out / "paper_s1_circumplex.png").read_bytes() == b"png new"
    assert not (out / "paper_s6_circumplex.png").exists()  # the old run's stale output
    assert (out / "notes.txt").read_text() == "the user's"  # not an output: untouched
    assert _siblings(out) == []


def test_a_copied_output_folder_still_counts_as_one(tmp_path):
    _paper_run(tmp_path / "paper", "old")
    shutil.copytree(tmp_path / "paper", tmp_path / "copy")
    _paper_run(tmp_path / "copy", "new")
    assert (tmp_path / "copy" / "report.md").read_text() == "new"


def test_made_by_judges_the_contents(tmp_path):
    folder = tmp_path / "f"
    folder.mkdir()
    assert made_by(folder) is None
    (folder / "report.md").write_text("x")
    assert made_by(folder) is None  # one known name alone is not a run
    (folder / "traces.parquet").write_text("x")
    assert made_by(folder) == "paper"  # every required output, nothing foreign
    (folder / "notes.txt").write_text("x")
    assert made_by(folder) is None
    (folder / "provenance.json").write_text(
        json.dumps({"package": "social-affect", "command": "run"})
    )
    assert made_by(folder) == "run"  # the marker decides
    (folder / "provenance.json").write_text(json.dumps({"package": "other", "command": "run"}))
    assert made_by(folder) is None
    (folder / "provenance.json").write_text("{not json")
    assert made_by(folder) is None


def test_another_commands_folder_needs_force(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "provenance.json").write_text(json.dumps({"package": "social-affect", "command": "run"}))
    with pytest.raises(UsageError, match="made by 'social-affect run'"):
        check_output_dir(out, command="paper")
    check_output_dir(out, command="run")


@pytest.mark.parametrize("error", [RuntimeError("boom"), KeyboardInterrupt()])
def test_an_error_while_staging_leaves_the_old_run(tmp_path, error):
    out = tmp_path / "paper"
    _paper_run(out, "old")
    before = _snapshot(out)
    with pytest.raises(type(error)), staged_output(out, command="paper") as stage:
        (stage / "report.md").write_text("half")
        assert stage.parent == out.parent and stage != out  # a sibling, never inside
        raise error
    assert _snapshot(out) == before
    assert _siblings(out) == []


def test_a_failure_at_any_point_of_the_swap_rolls_back(tmp_path, monkeypatch):
    out = tmp_path / "paper"
    _paper_run(out, "old", figures=("paper_s1_circumplex.png", "paper_s6_circumplex.png"))
    before = _snapshot(out)
    real_rename = os.rename
    renames = 0
    for fail_at in range(1, 20):
        calls = 0

        def flaky(src, dst, fail_at=fail_at):
            nonlocal calls
            calls += 1
            if calls == fail_at:
                raise OSError(28, "No space left on device")
            real_rename(src, dst)

        monkeypatch.setattr(outputs.os, "rename", flaky)
        try:
            _paper_run(out, "new")
        except OSError:
            assert _snapshot(out) == before, f"mixed folder after a failure at rename {fail_at}"
        else:
            renames = fail_at - 1
            break
        finally:
            monkeypatch.setattr(outputs.os, "rename", real_rename)
        assert _siblings(out) == []
    assert renames >= 8  # 4 displaced + 1 stale + 4 moved in: every one was tried
    assert (out / "report.md").read_text() == "new"


def test_sigint_during_the_swap_waits_until_the_folder_is_whole(tmp_path, monkeypatch):
    out = tmp_path / "paper"
    _paper_run(out, "old")
    real_rename = os.rename

    def interrupting(src, dst):
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C on the first rename of the swap
        real_rename(src, dst)

    monkeypatch.setattr(outputs.os, "rename", interrupting)
    with pytest.raises(KeyboardInterrupt):
        _paper_run(out, "new")
    monkeypatch.setattr(outputs.os, "rename", real_rename)
    assert (out / "report.md").read_text() == "new"
    assert (out / "paper_s1_circumplex.png").read_bytes() == b"png new"
    assert _siblings(out) == []


def test_deferred_sigint_delivers_the_signal_after_the_block():
    reached_end = False
    with pytest.raises(KeyboardInterrupt), outputs.deferred_sigint():
        os.kill(os.getpid(), signal.SIGINT)
        reached_end = True
    assert reached_end
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_provenance_header_says_what_produced_the_run():
    header = provenance_header("paper", ["social-affect", "paper", "--seeds", "2"])
    assert (header["package"], header["command"]) == ("social-affect", "paper")
    assert header["command_line"] == ["social-affect", "paper", "--seeds", "2"]
    written = datetime.fromisoformat(header["written_utc"])
    assert written.utcoffset() == timedelta(0)
    assert abs(datetime.now(written.tzinfo) - written) < timedelta(minutes=5)
    assert set(header["libraries"]) == set(outputs.VERSIONED)
    import numpy

    assert header["libraries"]["numpy"] == numpy.__version__
    root = Path(outputs.__file__).resolve().parent.parent
    head = subprocess.run(
        ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=False
    )
    if head.returncode == 0:  # a checkout (also under .ci/run, which tests a clone)
        assert header["git"]["commit"] == head.stdout.strip()
    else:
        assert header["git"] is None


def test_git_commit_ignores_a_repository_the_package_merely_sits_in(tmp_path):
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / "pkg").mkdir()
    assert outputs.git_commit(tmp_path / "pkg") is None


def test_provenance_leaves_first_and_arrives_last(tmp_path, monkeypatch):
    # a swap cut short by a hard kill then leaves a folder without provenance.json
    out = tmp_path / "paper"
    _paper_run(out, "old")
    real_rename = os.rename
    order: list[tuple[str, str]] = []

    def recording(src, dst):
        order.append((Path(src).parent.name, Path(src).name))
        real_rename(src, dst)

    monkeypatch.setattr(outputs.os, "rename", recording)
    _paper_run(out, "new")
    leaving = [name for parent, name in order if parent == "paper"]
    arriving = [name for parent, name in order if parent != "paper"]
    assert leaving[0] == "provenance.json" and arriving[-1] == "provenance.json"
    assert len(arriving) == 4
