"""Issue 36 (no silent failures, round two): runs that know what they are, folders that know their kind,
loaders that read regular files only, a full disk that names the file, messages that name the choices.

The sweep's cases (records committed, unique cells, YAML keys and alias bombs) are in tests/test_sweep.py.
"""

import contextlib
import hashlib
import json
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest
import torch

from trikaya_lite import deploy, pretrained
from trikaya_lite.cli import main
from trikaya_lite.experiment import load_run_agent, preset_config, read_log, train
from trikaya_lite.experiment.pipeline import PipelineSpec, run_pipeline

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A finished two-epoch DDPG run (seed 0)."""
    out = tmp_path_factory.mktemp("runs") / "seed0"
    train(preset_config("test", epochs=2), out, seed=0, quiet=True)
    return out


def _copy(run, to):
    shutil.copytree(run, to, ignore=shutil.ignore_patterns(".lock"))
    return to


@contextlib.contextmanager
def no_hang(seconds=60):
    """Fail (instead of hanging the suite) if the block takes longer than ``seconds``."""

    def expire(signum, frame):
        raise TimeoutError(f"hung for {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


# ---------------------------------------------------------------------- case 3: a run knows what it is
@pytest.mark.parametrize(
    "change, fragment",
    [
        ({"seed": 3}, "seed: 0 there, 3 now"),
        ({"config": preset_config("test", epochs=2, actor_lr=0.05)}, "config.actor_lr: 0.001 there, 0.05 now"),
    ],
)
def test_a_run_that_lost_its_run_json_refuses_another_command(finished_run, tmp_path, change, fragment):
    """Issue 36 §3: delete run.json, then `train --seed 3` (or --lr 0.05) took the seed-0 state as its own."""
    out = _copy(finished_run, tmp_path / "run")
    (out / "run.json").unlink()
    log = (out / "log.jsonl").read_text()
    options = {"config": preset_config("test", epochs=2), "seed": 0} | change
    with pytest.raises(
        ValueError,
        match=rf"holds a different run: its resume state last_epoch_0002\.json "
        rf"records .*{fragment}",
    ):
        train(options["config"], out, seed=options["seed"], quiet=True)
    assert not (out / "run.json").exists() and (out / "log.jsonl").read_text() == log
    # the command that made the run resumes it and writes its run.json back
    train(preset_config("test", epochs=2), out, seed=0, quiet=True)
    assert json.loads((out / "run.json").read_text()) == json.loads((finished_run / "run.json").read_text())


def test_the_state_is_checked_even_when_run_json_agrees_with_the_command(finished_run, tmp_path):
    """A run.json rewritten to the new command does not make the old state its own."""
    out = _copy(finished_run, tmp_path / "run")
    spec = json.loads((out / "run.json").read_text())
    (out / "run.json").write_text(json.dumps({**spec, "seed": 3}))
    with pytest.raises(ValueError, match=r"last_epoch_0002\.json records seed: 0 there, 3 now"):
        train(preset_config("test", epochs=2), out, seed=3, quiet=True)


def test_the_cli_refuses_another_seed_on_a_run_without_run_json(finished_run, tmp_path, capsys):
    out = _copy(finished_run, tmp_path / "run")
    (out / "run.json").unlink()
    assert main(["train", "--preset", "test", "--epochs", "2", "--seed", "3", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "seed: 0 there, 3 now" in err and not (out / "run.json").exists()


def test_a_failed_write_of_run_json_leaves_no_file_simulated(tmp_path, monkeypatch):
    """ENOSPC simulated at the fsync of run.json (the tmpfs tests below use a real full disk, when they can)."""
    import errno

    from trikaya_lite.experiment import folders

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(folders.os, "fsync", full)
    out = tmp_path / "run"
    with pytest.raises(ValueError, match=r"cannot write .*run\.json: No space left on device"):
        train(preset_config("test", epochs=0), out, seed=0, quiet=True)
    assert not (out / "run.json").exists() and not list(out.glob("*.tmp"))


@pytest.fixture
def small_tmpfs(tmp_path):
    """A real 2 MB tmpfs (mounting needs root and CAP_SYS_ADMIN; skipped where that is refused)."""
    mount = tmp_path / "tmpfs"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.decode().strip()}); the simulated test covers it")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def _fill(mount: Path, leave: int = 0) -> Path:
    """Fill ``mount`` until only about ``leave`` bytes are free; returns the filler file."""
    filler = mount / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError:
        pass
    finally:
        os.close(fd)
    os.truncate(filler, max(0, filler.stat().st_size - leave))
    return filler


def test_a_full_disk_names_run_json_and_leaves_it_unwritten(small_tmpfs, capsys):
    """Issue 36 §3 and §9: a full disk left an empty run.json ("run.json is corrupt" next time) and the CLI said
    "No space left on device: " naming no file. A real tmpfs, filled."""
    _fill(small_tmpfs)
    out = small_tmpfs / "run"
    assert main(["train", "--preset", "test", "--epochs", "0", "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and f"{out / 'run.json'}" in err
    assert not (out / "run.json").exists() and not list(out.glob("*.tmp"))


def test_a_disk_full_at_a_checkpoint_names_it_and_the_same_command_finishes_after(small_tmpfs, capsys):
    """Room for run.json, none for the first checkpoint: the file is named, nothing is half-written, and the
    same command, once there is room, runs the whole run."""
    filler = _fill(small_tmpfs, leave=16 * 1024)
    out = small_tmpfs / "run"
    command = ["train", "--preset", "test", "--epochs", "1", "--quiet", "--out", str(out)]
    assert main(command) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "checkpoints" in err and ".pt" in err
    assert not list(out.rglob("*.tmp")) and json.loads((out / "run.json").read_text())["seed"] == 0
    filler.unlink()
    assert main(command) == 0
    assert [r["epoch"] for r in read_log(out)] == [0, 1]


# ---------------------------------------------------------------------- case 6: folders record their kind
def test_folders_of_one_kind_refuse_output_of_another(finished_run, tmp_path):
    """Issue 36 §6: train into a pipeline folder, pipeline into a run or a sweep folder, all succeeded and mixed."""
    from trikaya_lite.experiment.sweep import load_sweep, run_sweep

    run = _copy(finished_run, tmp_path / "run")
    pipe = tmp_path / "pipe"
    pipe.mkdir()
    (pipe / "pipeline.json").write_text(json.dumps(PipelineSpec(preset="test").to_dict()))
    sweep_dir = tmp_path / "sweep"
    sweep_dir.mkdir()
    (sweep_dir / "sweep.json").write_text(json.dumps({"tasks": ["circular_track"], "seeds": [0], "out": "x"}))
    with pytest.raises(
        ValueError,
        match=r"pipe' is a pipeline folder \(it holds pipeline\.json\), not a run folder"
        r".*seed_N/<branch>",
    ):
        train("test", pipe, seed=0, quiet=True)
    with pytest.raises(ValueError, match=r"sweep' is a sweep folder \(it holds sweep\.json\), not a run folder"):
        train("test", sweep_dir, seed=0, quiet=True)
    for folder, kind in ((run, "run"), (sweep_dir, "sweep")):
        with pytest.raises(ValueError, match=rf"is a {kind} folder .*not a pipeline folder"):
            run_pipeline(PipelineSpec(preset="test"), folder, quiet=True)
    for folder, kind in ((run, "run"), (pipe, "pipeline")):
        sweep = load_sweep({"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(folder)})
        with pytest.raises(ValueError, match=rf"is a {kind} folder .*not a sweep folder"):
            run_sweep(sweep, workers=1, quiet=True)
    # a run that lost its run.json is still a run (its log and checkpoints say so)
    (run / "run.json").unlink()
    with pytest.raises(ValueError, match=r"is a run folder \(it holds log\.jsonl\)"):
        run_pipeline(PipelineSpec(preset="test"), run, quiet=True)
    assert not (pipe / "run.json").exists() and not (run / "pipeline.json").exists()
    assert not (sweep_dir / "pipeline.json").exists() and not (pipe / "sweep.json").exists()
    assert not [p for p in pipe.iterdir() if p.name not in ("pipeline.json", ".lock")]


# ---------------------------------------------------------------------- case 7: no hangs on special files
def _special(path: Path, kind: str) -> None:
    path.unlink()
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to("/dev/zero")


@pytest.mark.parametrize("name, kind", [("best.pt", "zero"), ("best.json", "fifo")])
def test_export_refuses_a_checkpoint_that_is_not_a_regular_file(finished_run, tmp_path, name, kind, capsys):
    """Issue 36 §7: export hung on best.pt -> /dev/zero and on a best.json named pipe."""
    run = _copy(finished_run, tmp_path / "run")
    _special(run / "checkpoints" / name, kind)
    with no_hang():
        assert main(["export", str(run), "--out", str(tmp_path / "a.npz")]) == 2
    err = capsys.readouterr().err
    what = "a character device" if kind == "zero" else "a named pipe"
    assert err.count("\n") == 1 and f"{run / 'checkpoints' / name} is {what}, not a regular file" in err
    assert not (tmp_path / "a.npz").exists()


def test_a_run_json_that_is_a_named_pipe_is_refused(finished_run, tmp_path):
    run = _copy(finished_run, tmp_path / "run")
    _special(run / "run.json", "fifo")
    with no_hang(), pytest.raises(ValueError, match=r"run\.json is a named pipe, not a regular file"):
        load_run_agent(run, "best")


def _copy_data(tmp_path, monkeypatch) -> Path:
    data = tmp_path / "data"
    shutil.copytree(pretrained.DATA, data)
    monkeypatch.setattr(pretrained, "DATA", data)
    pretrained.manifest.cache_clear()
    return data


@pytest.fixture
def data(tmp_path, monkeypatch):
    """A copy of the shipped data that a test may spoil; the manifest cache is cleared before and after."""
    yield _copy_data(tmp_path, monkeypatch)
    pretrained.manifest.cache_clear()


@pytest.mark.parametrize(
    "relative, kind, call",
    [
        ("circular_track/ticket.pt", "zero", lambda: pretrained.load_agent("circular_track", "ticket")),
        ("circular_track/logs.json", "fifo", lambda: pretrained.load_logs("circular_track")),
        ("manifest.json", "zero", lambda: pretrained.load_agent("circular_track", "ticket")),
    ],
)
def test_the_pretrained_loader_refuses_special_files(data, relative, kind, call):
    """Issue 36 §7 and §8: ticket.pt -> /dev/zero and a logs.json named pipe hung; manifest.json -> /dev/zero
    was a bare MemoryError."""
    _special(data / relative, kind)
    what = "a character device" if kind == "zero" else "a named pipe"
    with no_hang(), pytest.raises(ValueError, match=rf"{relative} is {what}, not a regular file"):
        call()


# ---------------------------------------------------------------------- case 5: the manifest's stem
def _edit_manifest(data: Path, edit) -> None:
    path = data / "manifest.json"
    manifest = json.loads(path.read_text())
    edit(manifest)
    path.write_text(json.dumps(manifest))
    pretrained.manifest.cache_clear()


def test_an_edited_stem_does_not_load_another_agent(data):
    """Issue 36 §5: changing only the ticket's stem made load_agent return the Full agent."""
    full_actor = pretrained.load_agent("circular_track", "full").actor.hidden
    assert pretrained.load_agent("circular_track", "ticket").actor.hidden != full_actor
    _edit_manifest(data, lambda m: m["agents"]["circular_track"]["ticket"].update(stem="circular_track/full"))
    with pytest.raises(
        ValueError,
        match=r"the entry of circular_track/ticket names the stem 'circular_track/full', "
        r"but its hashed files are",
    ):
        pretrained.load_agent("circular_track", "ticket")


def test_an_agent_outside_data_is_refused(data, tmp_path):
    """Issue 36 §5: a stem pointing outside data/ loaded, even with its files hashed in the manifest."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for suffix in (".pt", ".json"):
        shutil.copy(data / "circular_track" / f"full{suffix}", elsewhere / f"agent{suffix}")

    def outside(m):
        files = [f"../elsewhere/agent{suffix}" for suffix in (".pt", ".json")]
        m["agents"]["circular_track"]["ticket"].update(stem="../elsewhere/agent", files=files)
        for name, suffix in zip(files, (".pt", ".json")):
            m["files"][name] = {"sha256": hashlib.sha256((elsewhere / f"agent{suffix}").read_bytes()).hexdigest()}

    _edit_manifest(data, outside)
    with pytest.raises(ValueError, match=r"'\.\./elsewhere/agent' lies outside .*data; refusing it"):
        pretrained.load_agent("circular_track", "ticket")


def test_a_manifest_entry_whose_files_is_a_string_is_named(data):
    """Issue 36 §9: 'c is not listed in the manifest'."""
    _edit_manifest(data, lambda m: m["agents"]["circular_track"]["ticket"].update(files="circular_track/ticket.pt"))
    with pytest.raises(
        ValueError,
        match=r"the entry of circular_track/ticket must list its files as a list of "
        r"names, got 'files': 'circular_track/ticket\.pt'",
    ):
        pretrained.load_agent("circular_track", "ticket")


# ---------------------------------------------------------------------- case 9: messages naming file, task, choices
def test_an_unknown_task_for_the_logs_names_the_choices():
    with pytest.raises(
        ValueError,
        match=r"unknown task 'cartpole' for pretrained logs\.json; choose one of "
        r"\['circular_track', ",
    ):
        pretrained.load_logs("cartpole")
    with pytest.raises(ValueError, match=r"unknown task 'cartpole' for pretrained summary\.json; choose one of"):
        pretrained.load_summary("cartpole")


def test_a_checkpoint_of_another_size_names_the_file_and_the_task(finished_run):
    """Issue 36 §9: "architecture mismatch: actor.l1.weight has shape (100, 12)..." named neither."""
    from trikaya_lite import make
    from trikaya_lite.agents import DDPG
    from trikaya_lite.experiment.checkpoints import load_agent

    other = DDPG.for_env(make("planar_hit"), preset_config("test", hidden=(5, 5)), seed=0)
    stem = finished_run / "checkpoints" / "best"
    with pytest.raises(
        ValueError,
        match=rf"checkpoint {stem}\.pt holds an agent of task 'circular_track' "
        rf"\(observation size 4, actor hidden \[100, 100\]\); the agent to load it "
        rf"into has observation size \d+, actor hidden \[5, 5\].*architecture "
        rf"mismatch",
    ):
        load_agent(stem, other)


def test_export_of_a_sac_run_is_refused_up_front_and_writes_nothing(tmp_path, capsys):
    """Issue 36 §9: export wrote the .npz of a SAC run, then failed reading it back."""
    run = tmp_path / "sac"
    train("test", run, algo="sac", seed=0, quiet=True)
    assert main(["export", str(run), "--out", str(tmp_path / "sac.npz")]) == 2
    assert "is a SAC run" in capsys.readouterr().err and not (tmp_path / "sac.npz").exists()
    with pytest.raises(ValueError, match="a SAC agent's actor is a Gaussian policy"):
        deploy.export_actor(load_run_agent(run, "best"), tmp_path / "sac2.npz")
    assert not (tmp_path / "sac2.npz").exists()


def test_export_of_a_pipeline_folder_points_to_its_runs(finished_run, tmp_path, capsys):
    pipe = tmp_path / "pipe"
    _copy(finished_run, pipe / "seed_0" / "full")
    (pipe / "pipeline.json").write_text(json.dumps(PipelineSpec(preset="test").to_dict()))
    assert main(["export", str(pipe), "--out", str(tmp_path / "a.npz")]) == 2
    err = capsys.readouterr().err
    assert f"{pipe} is a pipeline folder, not a training run: export one of its runs, {pipe}/seed_N/<branch>" in err
    assert f"e.g. {pipe}/seed_0/full" in err and not (tmp_path / "a.npz").exists()
