"""The command line: complete --help, one-line errors, a tiny training run, resume refusals."""
import subprocess
import sys

import pytest
import torch

from trikaya_lite.cli import build_parser, main
from trikaya_lite.experiment import read_log

torch.set_num_threads(1)


def test_module_entry_point_lists_the_commands():
    out = subprocess.run([sys.executable, "-m", "trikaya_lite", "--help"], capture_output=True, text=True, check=True)
    assert "train" in out.stdout and "usage: trikaya" in out.stdout


def test_train_help_is_complete(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for option in ("--task", "--backend", "--hidden", "--critic-hidden", "--preset", "--seed", "--out", "--epochs",
                   "--steps-per-epoch", "--episodes-per-test", "--lr", "--tau", "--noise", "--no-csm", "--overwrite",
                   "--quiet", "--threads", "circular_track", "pymunk", "mujoco", "classroom", "thesis"):
        assert option in text, option


@pytest.mark.parametrize("argv, fragment", [
    (["train", "--hidden", "0", "5", "--out", "x"], "expected a positive integer, got '0'"),
    (["train", "--hidden", "5", "--out", "x"], "--hidden"),
    (["train", "--preset", "huge", "--out", "x"], "invalid choice: 'huge'"),
    (["train", "--backend", "bullet", "--out", "x"], "invalid choice: 'bullet'"),
    (["train", "--lr", "-1", "--out", "x"], "expected a positive finite number"),
    (["train"], "--out"),
    (["fly"], "invalid choice: 'fly'"),
    ([], "COMMAND"),
])
def test_bad_arguments_give_one_line_errors(capsys, argv, fragment):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "error:" in err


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
