"""The command line: complete --help, one-line errors, a tiny training run, resume refusals."""

import subprocess
import sys

import pytest
import torch

from trikaya_lite.cli import build_parser, main
from trikaya_lite.experiment import read_log

torch.set_num_threads(1)


@pytest.mark.slow
def test_module_entry_point_lists_the_commands():
    out = subprocess.run([sys.executable, "-m", "trikaya_lite", "--help"], capture_output=True, text=True, check=True)
    assert "train" in out.stdout and "usage: trikaya" in out.stdout


def test_train_help_is_complete(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for option in (
        "--task",
        "--backend",
        "--hidden",
        "--critic-hidden",
        "--preset",
        "--seed",
        "--out",
        "--epochs",
        "--steps-per-epoch",
        "--episodes-per-test",
        "--lr",
        "--tau",
        "--noise",
        "--no-csm",
        "--overwrite",
        "--quiet",
        "--threads",
        "circular_track",
        "pymunk",
        "mujoco",
        "classroom",
        "thesis",
    ):
        assert option in text, option


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["train", "--hidden", "0", "5", "--out", "x"], "expected a positive integer, got '0'"),
        (["train", "--hidden", "5", "--out", "x"], "--hidden"),
        (["train", "--preset", "huge", "--out", "x"], "invalid choice: 'huge'"),
        (["train", "--backend", "bullet", "--out", "x"], "invalid choice: 'bullet'"),
        (["train", "--lr", "-1", "--out", "x"], "expected a positive finite number"),
        (["train"], "--out"),
        (["fly"], "invalid choice: 'fly'"),
        ([], "COMMAND"),
    ],
)
def test_bad_arguments_give_one_line_errors(capsys, argv, fragment):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "error:" in err


@pytest.mark.slow
def test_train_command_runs_and_a_changed_command_on_the_same_out_is_a_one_line_error(tmp_path, capsys):
    out = str(tmp_path / "run")
    argv = ["train", "--preset", "test", "--hidden", "9", "9", "--seed", "2", "--epochs", "1", "--quiet", "--out", out]
    assert main(argv) == 0
    assert "done: 1 epochs" in capsys.readouterr().out
    assert [r["epoch"] for r in read_log(out)] == [0, 1]
    assert main(argv[:-2] + ["--lr", "5e-3", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds a different run" in err and "actor_lr" in err
    assert main(argv[:-2] + ["--lr", "5e-3", "--overwrite", "--out", out]) == 0


def test_parser_has_room_for_later_commands():
    from trikaya_lite import cli

    assert set(cli.COMMANDS) >= {"train"}
    assert build_parser().prog == "trikaya"


# ---------------------------------------------------------------------- issue 19: one line, exit 2
TINY = ["train", "--preset", "test", "--epochs", "0", "--quiet"]


def _one_line_error(capsys, fragment):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "error:" in err, err
    return err


@pytest.mark.slow
def test_a_second_process_on_the_same_out_is_refused_until_the_first_is_killed(tmp_path, capsys):
    """§2: two identical trainings both exited 0 and logged every epoch twice. SIGKILL must release the lock."""
    import os
    import signal

    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time\nfrom trikaya_lite.experiment.folders import locked\n"
            "with locked(sys.argv[1]):\n    print('locked', flush=True)\n    time.sleep(120)",
            str(out),
        ],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert main(TINY + ["--out", str(out)]) == 2
        _one_line_error(capsys, "is in use by another process")
        assert not (out / "run.json").exists()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert main(TINY + ["--out", str(out)]) == 0
    assert [r["epoch"] for r in read_log(out)] == [0]


def test_an_empty_out_is_refused(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(TINY + ["--out", ""])
    assert exit_info.value.code == 2
    _one_line_error(capsys, "argument --out: expected a path, got ''")


def test_bad_out_folders_are_one_line_errors(tmp_path, capsys, monkeypatch):
    """§9: FileExistsError, NotADirectoryError and PermissionError tracebacks before."""
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(TINY + ["--out", str(afile)]) == 2
    _one_line_error(capsys, "afile' is a file, not a folder")
    assert main(TINY + ["--out", str(afile / "run")]) == 2
    _one_line_error(capsys, "lies under")
    assert main(TINY + ["--seeds", "0", "1", "--out", str(afile)]) == 2
    _one_line_error(capsys, "lies under")
    from pathlib import Path

    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "mkdir", refuse)  # the suite may run as root, for whom nothing is refused
    assert main(TINY + ["--out", str(tmp_path / "locked_away")]) == 2
    _one_line_error(capsys, "cannot create out")


def test_export_to_a_bad_place_is_a_one_line_error(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(TINY + ["--hidden", "5", "5", "--out", str(run)]) == 0
    afile = tmp_path / "afile"
    afile.write_text("x")
    capsys.readouterr()
    assert main(["export", str(run), "--out", str(afile / "policy.npz")]) == 2
    _one_line_error(capsys, "policy.npz': its folder")
    assert main(["export", str(run), "--out", str(tmp_path)]) == 2
    _one_line_error(capsys, "is a folder")
    (run / "run.json").write_text("{")
    assert main(["export", str(run), "--out", str(tmp_path / "p.npz")]) == 2
    _one_line_error(capsys, "run.json is corrupt")


def test_a_huge_learning_rate_says_training_diverged(tmp_path, capsys):
    """§12: --lr 1e9 reported 'action must be finite'."""
    argv = ["train", "--preset", "test", "--epochs", "2", "--lr", "1e9", "--quiet", "--out", str(tmp_path / "r")]
    assert main(argv) == 2
    _one_line_error(capsys, "training diverged at epoch 1 (non-finite parameters); lower the learning rate")
