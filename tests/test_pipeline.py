"""The three-branch pipeline end to end with the tiny 'test' budget (shapes and files, not outcomes)."""
import json

import numpy as np
import pytest
import torch

from trikaya_lite import pruning
from trikaya_lite.experiment.logs import read_log
from trikaya_lite.experiment.pipeline import PipelineSpec, default_sparsity, run_pipeline
from trikaya_lite.experiment.train import load_run_agent


@pytest.fixture(scope="module")
def osmp_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pipeline_osmp")
    spec = PipelineSpec(task="circular_track", preset="test", seeds=(0,))
    return out, spec, run_pipeline(spec, out, quiet=True)


def test_pipeline_writes_every_branch_summary_and_figure(osmp_run):
    out, spec, summary = osmp_run
    for branch in ("full", "ticket", "random_short"):
        rows = read_log(out / "seed_0" / branch)
        assert [r["epoch"] for r in rows] == list(range(spec.full_config().epochs + 1))
    assert (out / "figures" / "returns.png").stat().st_size > 10_000
    assert (out / "figures" / "constraint_violation.png").exists()
    assert json.loads((out / "summary.json").read_text())["branches"].keys() == summary["branches"].keys()
    text = (out / "summary.md").read_text()
    assert "Ticket (LTH)" in text and "Reference policies" in text and "tracker" in text
    assert "Random Short" in summary["verdict"]


def test_ticket_is_the_rewind_agent_sliced_to_the_osmp_survivors(osmp_run):
    out, spec, summary = osmp_run
    found = json.loads((out / "seed_0" / "pruning.json").read_text())
    assert found["method"] == "osmp" and found["actor_hidden"] == [1, 1]
    assert summary["branches"]["ticket"]["actor_hidden"] == [1, 1]
    assert summary["branches"]["random_short"]["actor_hidden"] == [1, 1]
    assert summary["branches"]["ticket"]["critic_hidden"] == [100, 100]  # the critic is not pruned by default
    rewind = load_run_agent(out / "seed_0" / "full", 1)
    ticket_start = load_run_agent(out / "seed_0" / "ticket", 0)
    expected = pruning.slice_ticket(rewind.actor, found["actor_survivors"])
    for name in ("l1", "l2", "l3"):
        np.testing.assert_allclose(getattr(ticket_start.actor, name).weight.detach(),
                                   getattr(expected, name).weight.detach(), atol=1e-6)
    assert summary["branches"]["full"]["parameters"] > 50 * summary["branches"]["ticket"]["actor_flops"] / 2 / 10


def _same_networks(a, b) -> bool:
    return all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))


def test_random_short_starts_from_the_tickets_critic_and_its_own_actor(osmp_run):
    """Algorithm 4.5: the actor's initialisation is the one difference between Ticket and Random Short."""
    out, spec, summary = osmp_run
    assert spec.random_short_critic == "ticket"
    ticket, short = (load_run_agent(out / "seed_0" / b, 0) for b in ("ticket", "random_short"))
    assert _same_networks(ticket.critic, short.critic) and _same_networks(ticket.critic_target, short.critic_target)
    assert not _same_networks(ticket.actor, short.actor)
    assert _same_networks(short.actor, short.actor_target)
    assert "the ticket's critic" in (out / "summary.md").read_text()


def test_random_short_with_a_fresh_critic_is_the_named_ablation(tmp_path):
    spec = PipelineSpec(task="circular_track", preset="test", seeds=(0,), random_short_critic="fresh")
    run_pipeline(spec, tmp_path, quiet=True)
    ticket, short = (load_run_agent(tmp_path / "seed_0" / b, 0) for b in ("ticket", "random_short"))
    assert not _same_networks(ticket.critic, short.critic)
    assert "fresh critic of its own" in (tmp_path / "summary.md").read_text()
    with pytest.raises(ValueError, match="random_short_critic must be one of .*'rewound'"):
        PipelineSpec(random_short_critic="rewound")


def test_rerunning_a_finished_pipeline_skips_every_stage(osmp_run):
    out, spec, summary = osmp_run
    before = {p: p.stat().st_mtime_ns for p in out.rglob("log.jsonl")}
    again = run_pipeline(spec, out, quiet=True)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("log.jsonl")} == before
    assert again["branches"]["ticket"]["J"] == summary["branches"]["ticket"]["J"]


def test_a_different_pipeline_in_the_same_folder_is_refused(osmp_run):
    out, spec, _ = osmp_run
    with pytest.raises(ValueError, match="different pipeline"):
        run_pipeline(PipelineSpec(task="circular_track", preset="test", seeds=(0,), sparsity=0.9), out, quiet=True)


def test_imp_pipeline_prunes_in_rounds_and_can_prune_the_critic(tmp_path, monkeypatch):
    from trikaya_lite.experiment.train import Trainer
    spec = PipelineSpec(task="circular_track", preset="test", method="imp", sparsity=0.9, rounds=2,
                        epochs_between=1, prune_critic=True, hidden=(20, 20), seeds=(1,))
    bars, collect = [], Trainer.collect
    monkeypatch.setattr(Trainer, "collect", lambda self, steps, learn, desc: (bars.append(desc),
                                                                              collect(self, steps, learn, desc)))
    summary = run_pipeline(spec, tmp_path, quiet=True)
    # the IMP epochs' bars name their pruning round (Algorithm 4.4, lines 9-24)
    assert [d for d in bars if "pruning round" in d] == ["seed 1: pruning round 1", "seed 1: pruning round 2"]
    found = json.loads((tmp_path / "seed_1" / "pruning.json").read_text())
    assert found["rounds_run"] == 2 and len(found["rho_history"]) == 2
    assert found["actor_hidden"] == [2, 2] == found["critic_hidden"]
    assert summary["branches"]["ticket"]["critic_hidden"] == [2, 2]


def test_defaults_follow_tables_5_1_and_5_4():
    assert default_sparsity("circular_track") == ((100, 100), 0.99)
    assert default_sparsity("circular_track", csm=False) == ((200, 200), 0.90)
    assert PipelineSpec(task="circular_track").method == "osmp"
    with pytest.raises(ValueError, match=r"zeta must lie in \(0, 1\)"):
        PipelineSpec(sparsity=1.5)
    with pytest.raises(ValueError, match="method must be"):
        PipelineSpec(method="random")


def test_cli_pipeline_without_csm_uses_table_5_4_and_compares_with_csm_on(osmp_run, tmp_path, capsys):
    from trikaya_lite.cli import main
    from trikaya_lite.experiment.analysis import branch_logs, hypothesis_1
    off = tmp_path / "off"
    assert main(["pipeline", "--preset", "test", "--no-csm", "--out", str(off), "--quiet"]) == 0
    assert "Random Short" in capsys.readouterr().out
    summary = json.loads((off / "summary.json").read_text())
    assert summary["branches"]["full"]["actor_hidden"] == [200, 200]
    assert summary["branches"]["ticket"]["actor_hidden"] == [20, 20]
    gaps = {}
    for side, folder in (("on", osmp_run[0]), ("off", off)):
        logs = branch_logs(folder, json.loads((folder / "pipeline.json").read_text())["seeds"])
        gaps[side] = [logs["full"][s][-1]["J"] - logs["ticket"][s][-1]["J"] for s in logs["full"]]
    h = hypothesis_1(gaps["on"], gaps["off"])   # Section 5.7's comparison of the two folders
    assert h["D"] == pytest.approx(gaps["off"][0] - gaps["on"][0]) and h["verdict"] == "too few seeds"


def test_cli_pipeline_can_use_the_numpy_update(tmp_path):
    from trikaya_lite.cli import main
    out = tmp_path / "numpy"
    assert main(["pipeline", "--preset", "test", "--update-backend", "numpy", "--out", str(out), "--quiet"]) == 0
    spec = json.loads((out / "pipeline.json").read_text())
    assert spec["overrides"] == {"update_backend": "numpy"}
    run = json.loads((out / "seed_0" / "ticket" / "run.json").read_text())
    assert run["config"]["update_backend"] == "numpy"


def test_the_progress_bars_name_the_branch_or_pruning_round_they_train():
    from trikaya_lite.experiment.pipeline import progress_label
    assert progress_label(0, branch="full") == "seed 0: Full"
    assert progress_label(3, branch="ticket") == "seed 3: Ticket (LTH)"
    assert progress_label(1, branch="random_short") == "seed 1: Random Short"
    assert progress_label(2, pruning_round=4) == "seed 2: pruning round 4"
    with pytest.raises(ValueError, match="unknown branch 'short'"):
        progress_label(0, branch="short")
    with pytest.raises(ValueError, match="either a branch or a pruning round"):
        progress_label(0)


def test_run_seed_gives_each_branch_bar_its_name(tmp_path, monkeypatch):
    """The bar of each training run of one seed, in order: Full, Ticket, Random Short (Section 5.1.1)."""
    from trikaya_lite.experiment import pipeline
    labels = []
    monkeypatch.setattr(pipeline, "train", lambda *args, desc, **kwargs: labels.append(desc))
    monkeypatch.setattr(pipeline, "load_run_agent", lambda *args: None)
    seed_dir = tmp_path / "seed_5"
    seed_dir.mkdir()
    (seed_dir / "pruning.json").write_text(json.dumps({"actor_hidden": [1, 1], "critic_hidden": [100, 100]}))
    pipeline.run_seed(PipelineSpec(preset="test"), tmp_path, 5, quiet=True)
    assert labels == ["seed 5: Full", "seed 5: Ticket (LTH)", "seed 5: Random Short"]
