"""SAC (thesis Appendix A): the squashed Gaussian, Eq. A.4's target, the temperature, training, pruning, CLI."""

import copy
import csv
import itertools
import json
import math

import numpy as np
import pytest
import torch

from trikaya_lite import make, pruning
from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.agents.sac import SAC, SACConfig, SquashedGaussianActor, squashed_gaussian_log_prob
from trikaya_lite.cli import main
from trikaya_lite.experiment import VOLATILE_COLUMNS, RunSpec, load_run_agent, preset_config, read_log, train
from trikaya_lite.experiment.checkpoints import checkpoint_exists
from trikaya_lite.experiment.logs import SAC_COLUMNS
from trikaya_lite.experiment.pipeline import PipelineSpec, run_pipeline
from trikaya_lite.experiment.sweep import cell_name, load_sweep
from trikaya_lite.experiment.train import config_for

torch.set_num_threads(1)

NETWORKS = ("actor", "critic", "critic2", "critic_target", "critic2_target")


def stable(rows):
    return [{k: v for k, v in row.items() if k not in VOLATILE_COLUMNS} for row in rows]


def params(agent):
    return torch.cat(
        [p.detach().flatten() for name in NETWORKS for p in getattr(agent, name).parameters()]
        + [agent.log_alpha.detach().reshape(1)]
    )


def tiny_agent(config=None, seed=0, obs_dim=3, action_dim=2, action_scale=1.0):
    config = config or SACConfig(hidden=(8, 6), warmup=0, batch_size=16, replay_capacity=1000)
    return SAC(obs_dim, action_dim, -np.ones(obs_dim), np.ones(obs_dim), config, seed=seed, action_scale=action_scale)


def fill_replay(agent, n=64, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        agent.store(
            rng.uniform(-1, 1, agent.obs_dim),
            rng.uniform(-1, 1, agent.action_dim),
            rng.normal(),
            rng.uniform(-1, 1, agent.obs_dim),
            bool(rng.random() < 0.1),
        )


@pytest.fixture(scope="module")
def env():
    return make("circular_track", backend="pymunk", csm=True)


# ---------------------------------------------------------------------- config
def test_config_shares_ddpg_defaults_and_rejects_bad_values():
    sac, ddpg = SACConfig(), DDPGConfig()
    shared = (
        "hidden",
        "critic_hidden",
        "actor_lr",
        "critic_lr",
        "batch_size",
        "gamma",
        "tau",
        "replay_capacity",
        "warmup",
        "epochs",
        "steps_per_epoch",
        "steps_per_fit",
        "episodes_per_test",
        "critic_action_layer",
    )
    assert {k: getattr(sac, k) for k in shared} == {k: getattr(ddpg, k) for k in shared}
    assert SACConfig.from_dict(sac.to_dict()) == sac
    for bad, fragment in [
        ({"alpha": 0.0}, "alpha must be"),
        ({"alpha_lr": -1.0}, "alpha_lr must be"),
        ({"log_std_min": 2.0, "log_std_max": -1.0}, "log_std_min"),
        ({"target_entropy": float("nan")}, "target_entropy"),
        ({"learn_alpha": 1}, "learn_alpha"),
        ({"hidden": (0, 3)}, "hidden"),
        ({"tau": 0.0}, "tau"),
        ({"update_backend": "numpy"}, "torch update only"),
    ]:
        with pytest.raises(ValueError, match=fragment):
            SACConfig(**bad)
    with pytest.raises(ValueError, match="unknown SACConfig fields"):
        SACConfig.from_dict({"noise_sigma": 0.2})


def test_presets_carry_over_except_ddpg_only_entries():
    classroom = config_for("sac", "classroom")
    assert isinstance(classroom, SACConfig)
    ddpg = preset_config("classroom")
    assert (classroom.epochs, classroom.steps_per_epoch, classroom.tau, classroom.warmup) == (
        ddpg.epochs,
        ddpg.steps_per_epoch,
        ddpg.tau,
        ddpg.warmup,
    )
    assert config_for("sac", "test", hidden=(4, 4), noise=None).hidden == (4, 4)
    with pytest.raises(ValueError, match="DDPG options"):
        config_for("sac", "test", noise_sigma=0.3)
    with pytest.raises(ValueError, match="torch update only"):
        config_for("sac", "test", update_backend="numpy")
    with pytest.raises(ValueError, match="algo must be one of"):
        config_for("td3", "test")


# ---------------------------------------------------------------------- the squashed Gaussian
def test_log_prob_agrees_with_a_numeric_change_of_variables():
    """log pi(a) against log of d/da P(A <= a), P(A <= a) = Phi((atanh(a / sc) - mu) / sigma), per dimension."""

    def cdf(a, mu, sigma, scale):
        return 0.5 * (1.0 + math.erf((math.atanh(a / scale) - mu) / sigma / math.sqrt(2.0)))

    mean = torch.tensor([[0.3, -1.2]], dtype=torch.float64)
    log_std = torch.tensor([[math.log(0.7), math.log(1.9)]], dtype=torch.float64)
    for scale in (1.0, 2.5):
        for u0, u1 in [(-2.5, 0.1), (0.0, -0.4), (1.1, 3.0), (-0.3, -2.0)]:
            u = torch.tensor([[u0, u1]], dtype=torch.float64)
            analytic = float(squashed_gaussian_log_prob(u, mean, log_std, scale))
            numeric = 0.0
            for j, uj in enumerate((u0, u1)):
                a, h = scale * math.tanh(uj), 1e-6 * scale
                mu, sigma = float(mean[0, j]), math.exp(float(log_std[0, j]))
                numeric += math.log((cdf(a + h, mu, sigma, scale) - cdf(a - h, mu, sigma, scale)) / (2 * h))
            assert analytic == pytest.approx(numeric, abs=1e-4), (scale, u0, u1)


def test_log_prob_stays_finite_where_tanh_saturates_in_float32():
    u = torch.tensor([[12.0], [-15.0]])
    logp = squashed_gaussian_log_prob(u, torch.zeros(2, 1), torch.zeros(2, 1))
    assert torch.isfinite(logp).all()
    # log(1 - tanh(u)^2) ~ log 4 - 2|u| for large |u|: the correction grows, it does not become -log(0)
    expected = -0.5 * u[:, 0] ** 2 - 0.5 * math.log(2 * math.pi) - (math.log(4.0) - 2 * u[:, 0].abs())
    torch.testing.assert_close(logp, expected, rtol=1e-5, atol=1e-4)


def test_actor_shapes_clamped_log_std_and_reparameterised_sample():
    actor = SquashedGaussianActor(3, 2, (5, 4), action_scale=2.0, log_std_min=-3.0, log_std_max=0.5)
    assert actor.l3.out_features == 4 and actor.l1.weight.shape == (5, 3) and actor.l2.weight.shape == (4, 5)
    with torch.no_grad():
        actor.l3.bias[2:] = torch.tensor([10.0, -10.0])  # log-std rows far outside the bounds
    s, eps = torch.randn(7, 3), torch.randn(7, 2)
    mean, log_std = actor.mean_log_std(s)
    assert mean.shape == log_std.shape == (7, 2)
    assert torch.all(log_std[:, 0] == 0.5) and torch.all(log_std[:, 1] == -3.0)
    action, logp = actor.sample(s, eps)
    assert action.shape == (7, 2) and logp.shape == (7,) and torch.all(action.abs() <= 2.0)
    torch.testing.assert_close(action, 2.0 * torch.tanh(mean + torch.exp(log_std) * eps))
    torch.testing.assert_close(actor(s), 2.0 * torch.tanh(mean))  # forward: the deterministic policy
    action.sum().backward()  # reparameterised: gradients reach the hidden layers
    assert actor.l1.weight.grad is not None and actor.l1.weight.grad.abs().sum() > 0


def test_agent_acts_in_bounds_and_rejects_bad_input(env):
    agent = SAC.for_env(env, config_for("sac", "test"), seed=0)
    obs, _ = env.reset(seed=3)
    action = agent.act(obs)
    assert action.shape == (1,) and action.dtype == np.float64 and np.all(np.abs(action) <= 1.0)
    np.testing.assert_allclose(agent.frozen_policy()(obs), action, atol=1e-6)
    explored = np.array([agent.explore(obs) for _ in range(50)])
    assert np.all(np.abs(explored) <= 1.0) and explored.std() > 0.1  # sigma starts near 1: it explores
    for bad in (np.zeros(agent.obs_dim + 1), np.full(agent.obs_dim, np.nan)):
        with pytest.raises(ValueError, match="observation must be"):
            agent.act(bad)
        with pytest.raises(ValueError, match="observation must be"):
            agent.explore(bad)
    with pytest.raises(ValueError, match="transition reward must be finite"):
        agent.store(obs, action, float("nan"), obs, False)
    with pytest.raises(ValueError, match="observations must be"):
        agent.entropy(np.zeros((0, agent.obs_dim)), np.random.default_rng(0))
    with pytest.raises(ValueError, match="SACConfig"):
        SAC(3, 1, -np.ones(3), np.ones(3), DDPGConfig())


def test_entropy_metric_is_the_mean_negative_log_prob_of_fresh_samples():
    agent = tiny_agent()
    obs = np.random.default_rng(1).uniform(-1, 1, (200, agent.obs_dim))
    value = agent.entropy(obs, np.random.default_rng(7))
    eps = torch.from_numpy(np.random.default_rng(7).standard_normal((200, agent.action_dim), dtype=np.float32))
    with torch.no_grad():
        _, logp = agent.actor.sample(agent.normalize(torch.as_tensor(obs, dtype=torch.float32)), eps)
    assert value == pytest.approx(float(-logp.mean()), rel=1e-6)
    # the untrained policy is tanh(N(~0, ~1)) per dimension: below the uniform's log 2, well above 0
    assert 0.3 * agent.action_dim < value < math.log(2.0) * agent.action_dim


# ---------------------------------------------------------------------- Eq. A.4, the temperature, one update
def test_clipped_double_q_target_by_hand_on_a_tiny_batch():
    agent = tiny_agent(SACConfig(hidden=(8, 6), alpha=0.37, learn_alpha=False, gamma=0.9, warmup=0))
    with torch.no_grad():  # Q2' - b3 = -(Q1' - b3): the two target critics disagree in both directions
        agent.critic_target.l3.weight.mul_(300.0)
        agent.critic2_target.load_state_dict(agent.critic_target.state_dict())
        agent.critic2_target.l3.weight.neg_()
    rng = np.random.default_rng(0)
    n = 64
    next_obs_n = torch.as_tensor(rng.uniform(-1, 1, (n, 3)), dtype=torch.float32)
    reward = torch.as_tensor(rng.normal(size=n), dtype=torch.float32)
    terminated = torch.zeros(n)
    terminated[[2, 40]] = 1.0
    eps = torch.as_tensor(rng.standard_normal((n, 2)), dtype=torch.float32)
    y = agent.soft_bellman_target(reward, next_obs_n, terminated, eps)
    picked = set()
    for i in range(n):
        with torch.no_grad():
            mean, log_std = agent.actor.mean_log_std(next_obs_n[i : i + 1])
        u = [float(mean[0, j]) + math.exp(float(log_std[0, j])) * float(eps[i, j]) for j in range(2)]
        a = torch.tensor([[math.tanh(uj) for uj in u]])
        log_pi = sum(
            -0.5 * float(eps[i, j]) ** 2
            - float(log_std[0, j])
            - 0.5 * math.log(2 * math.pi)
            - math.log(1.0 - math.tanh(u[j]) ** 2)
            for j in range(2)
        )
        with torch.no_grad():
            q1 = float(agent.critic_target(next_obs_n[i : i + 1], a))
            q2 = float(agent.critic2_target(next_obs_n[i : i + 1], a))
        picked.add(q1 < q2)
        expected = float(reward[i]) + (0.0 if terminated[i] else 0.9 * (min(q1, q2) - 0.37 * log_pi))
        assert float(y[i]) == pytest.approx(expected, rel=1e-4, abs=1e-4), i
    assert picked == {True, False}, "the batch should exercise both branches of the min"
    assert float(y[2]) == float(reward[2]) and float(y[40]) == float(reward[40])  # no successor value


def test_temperature_rises_below_the_target_entropy_and_falls_above_it():
    for target, direction in ((5.0, +1), (-20.0, -1)):  # 5 > the largest entropy of tanh-squashed 2-D actions
        agent = tiny_agent(SACConfig(hidden=(8, 6), target_entropy=target, alpha_lr=1e-2, warmup=0, batch_size=16))
        fill_replay(agent)
        alphas = [agent.alpha]
        for _ in range(20):
            agent.update()
            alphas.append(agent.alpha)
        assert all(direction * (b - a) > 0 for a, b in itertools.pairwise(alphas)), (target, alphas[:4])
    agent = tiny_agent()
    logp = torch.full((16,), -agent.target_entropy - 0.5)  # entropy 0.5 above the target
    assert float(agent.temperature_loss(logp).detach()) == pytest.approx(0.5 * agent.alpha)  # > 0: lowering alpha helps


def test_fixed_temperature_stays_fixed():
    agent = tiny_agent(SACConfig(hidden=(8, 6), alpha=0.2, learn_alpha=False, warmup=0, batch_size=16))
    fill_replay(agent)
    for _ in range(5):
        agent.update()
    assert agent.alpha == pytest.approx(0.2) and "alpha" not in agent.last_losses and agent.alpha_optim is None


def test_one_update_changes_every_network_and_keeps_them_finite():
    agent = tiny_agent()
    fill_replay(agent)
    before = {name: copy.deepcopy(getattr(agent, name).state_dict()) for name in NETWORKS}
    alpha = agent.alpha
    agent.update()
    for name in NETWORKS:
        after = getattr(agent, name).state_dict()
        assert any(not torch.equal(before[name][k], after[k]) for k in after if "mask" not in k), name
    assert agent.alpha != alpha and agent.updates == 1
    assert set(agent.last_losses) == {"critic", "actor", "alpha"}
    assert agent.parameters_finite()


def test_actor_delay_trains_only_the_critics_first():
    agent = tiny_agent(SACConfig(hidden=(8, 6), actor_delay=3, warmup=0, batch_size=16))
    fill_replay(agent)
    actor = copy.deepcopy(agent.actor.state_dict())
    for _ in range(3):
        agent.update()
    assert all(torch.equal(actor[k], v) for k, v in agent.actor.state_dict().items())
    assert set(agent.last_losses) == {"critic"} and agent.alpha == 1.0
    agent.update()
    assert "actor" in agent.last_losses


def test_state_dict_round_trip_and_a_different_architecture_is_refused():
    agent = tiny_agent(seed=1)
    fill_replay(agent)
    for _ in range(3):
        agent.update()
    clone = SAC.from_spec(json.loads(json.dumps(agent.spec())))
    clone.load_state_dict(agent.state_dict())
    assert torch.equal(params(clone), params(agent)) and clone.updates == 3
    assert clone.alpha_optim.state_dict()["state"][0]["step"] == agent.alpha_optim.state_dict()["state"][0]["step"]
    with pytest.raises(ValueError, match="architecture mismatch"):
        tiny_agent(SACConfig(hidden=(8, 5), warmup=0)).load_state_dict(agent.state_dict())
    with pytest.raises(ValueError, match="not a SAC agent spec"):
        SAC.from_spec({**agent.spec(), "algo": "ddpg"})


def test_imp_prunes_both_twin_critics_alike_and_masks_survive_updates():
    agent = tiny_agent(SACConfig(hidden=(10, 10), warmup=0, batch_size=16))
    fill_replay(agent)
    result = pruning.imp(agent, 0.6, 2, 1, lambda: [agent.update() for _ in range(3)], prune_critic=True)
    for net in (agent.actor, agent.critic, agent.critic2):
        assert pruning.alive_fraction(net) == pytest.approx((0.4, 0.4))
    for online, target in ((agent.critic, agent.critic_target), (agent.critic2, agent.critic2_target)):
        assert torch.equal(online.mask1, target.mask1) and torch.equal(online.mask2, target.mask2)
    assert result.critic_survivors == pruning.survivors(agent.critic)
    for _ in range(5):
        agent.update()
    for net in (agent.actor, agent.critic2):
        dead = net.mask1 == 0
        assert torch.all(net.l1.weight[dead] == 0) and torch.all(net.l1.bias[dead] == 0)


# ---------------------------------------------------------------------- training loop
@pytest.fixture(scope="module")
def sac_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sac") / "run"
    return out, train("test", out, seed=0, quiet=True, algo="sac")


def test_train_sac_logs_entropy_and_temperature_and_checkpoints(sac_run):
    out, result = sac_run
    rows = read_log(out)
    assert [r["epoch"] for r in rows] == [0, 1, 2]
    with open(out / "log.csv") as f:
        assert tuple(next(csv.reader(f))) == SAC_COLUMNS
    for row in rows:
        assert math.isfinite(row["E"]) and row["alpha"] > 0
    assert rows[0]["alpha"] == 1.0 and rows[-1]["alpha"] != 1.0  # learned
    assert json.loads((out / "run.json").read_text())["algo"] == "sac"
    for stem in ("epoch_000", "epoch_001", "epoch_002", "best", "last_epoch_0002"):
        assert checkpoint_exists(out / "checkpoints" / stem), stem
    last = load_run_agent(out, "last")
    assert isinstance(last, SAC) and torch.equal(params(last), params(result.agent))
    assert isinstance(load_run_agent(out, 0), SAC)


# the crash-and-resume test of SAC is test_experiment_train.py::test_crash_mid_epoch_then_resume_gives_the_same_log_and_agent


def test_run_specs_without_algo_are_ddpg_and_algorithms_do_not_mix(sac_run):
    ddpg = RunSpec(preset_config("test"))
    assert ddpg.algo == "ddpg" and "algo" not in ddpg.to_dict()  # DDPG's run.json is unchanged
    assert RunSpec.from_dict(ddpg.to_dict()) == ddpg
    sac = RunSpec(config_for("sac", "test"))
    assert sac.algo == "sac" and RunSpec.from_dict(sac.to_dict()) == sac
    with pytest.raises(ValueError, match="needs a SACConfig"):
        RunSpec(preset_config("test"), algo="sac")
    out, _ = sac_run
    with pytest.raises(ValueError, match="holds a different run"):
        train("test", out, seed=0, quiet=True)  # a DDPG run into the SAC run's folder
    with pytest.raises(ValueError, match="algo must be one of"):
        train("test", None, quiet=True, algo="ppo")


# ---------------------------------------------------------------------- pipeline, CLI, sweep
@pytest.mark.slow
def test_sac_pipeline_ticket_is_the_masked_rewind_agent_sliced(tmp_path):
    spec = PipelineSpec(task="circular_track", preset="test", seeds=(0,), algo="sac", prune_critic=True, sparsity=0.9)
    summary = run_pipeline(spec, tmp_path, quiet=True)
    assert json.loads((tmp_path / "pipeline.json").read_text())["algo"] == "sac"
    found = json.loads((tmp_path / "seed_0" / "pruning.json").read_text())
    assert found["actor_hidden"] == [10, 10] and found["critic_hidden"] == [10, 10]
    assert [len(s) for s in found["critic2_survivors"]] == [10, 10]
    rewind = load_run_agent(tmp_path / "seed_0" / "full", 1)
    ticket = load_run_agent(tmp_path / "seed_0" / "ticket", 0)
    assert isinstance(ticket, SAC) and ticket.actor.hidden == (10, 10) and ticket.critic2.hidden == (10, 10)

    def masked(net, survivor_sets):
        net = copy.deepcopy(net)
        masks = [torch.zeros(n) for n in net.hidden]
        for mask, keep in zip(masks, survivor_sets):
            mask[keep] = 1.0
        net.set_row_masks(*masks)
        return net

    s = torch.as_tensor(np.random.default_rng(0).uniform(-1, 1, (32, ticket.obs_dim)), dtype=torch.float32)
    a = torch.rand(32, ticket.action_dim) * 2 - 1
    with torch.no_grad():
        full_actor = masked(rewind.actor, found["actor_survivors"])
        for got, want in zip(ticket.actor.mean_log_std(s), full_actor.mean_log_std(s)):
            torch.testing.assert_close(got, want, atol=1e-6, rtol=1e-5)
        for name, sets in (
            ("critic", found["critic_survivors"]),
            ("critic2", found["critic2_survivors"]),
            ("critic2_target", found["critic2_survivors"]),
        ):
            torch.testing.assert_close(
                getattr(ticket, name)(s, a), masked(getattr(rewind, name), sets)(s, a), atol=1e-5, rtol=1e-5
            )
    for branch in ("full", "ticket", "random_short"):
        rows = read_log(tmp_path / "seed_0" / branch)
        assert [r["epoch"] for r in rows] == [0, 1, 2] and all(math.isfinite(r["E"]) for r in rows)
    assert summary["branches"]["random_short"]["actor_hidden"] == [10, 10]


def test_cli_algo_sac_trains_and_bad_combinations_are_one_line_errors(tmp_path, capsys):
    out = str(tmp_path / "run")
    assert (
        main(
            [
                "train",
                "--algo",
                "sac",
                "--preset",
                "test",
                "--epochs",
                "1",
                "--hidden",
                "6",
                "6",
                "--quiet",
                "--out",
                out,
            ]
        )
        == 0
    )
    assert "done: 1 epochs" in capsys.readouterr().out
    assert isinstance(load_run_agent(out, "last"), SAC) and "E" in read_log(out)[-1]
    for extra, fragment in ((["--update-backend", "numpy"], "torch update only"), (["--sigma", "0.3"], "DDPG options")):
        code = main(["train", "--algo", "sac", "--preset", "test", *extra, "--out", str(tmp_path / "bad")])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and fragment in err
    with pytest.raises(SystemExit):
        main(["pipeline", "--algo", "ppo", "--out", str(tmp_path / "p")])
    assert "invalid choice: 'ppo'" in capsys.readouterr().err


def test_sweep_algorithm_key_names_sac_cells_and_keeps_ddpg_names(tmp_path):
    sweep = load_sweep(
        {
            "preset": "test",
            "tasks": ["circular_track"],
            "seeds": [0],
            "out": str(tmp_path),
            "algorithm": ["ddpg", "sac"],
        }
    )
    cells = sweep.cells()
    assert list(cells) == ["circular_track_csm-on_z0.99", "circular_track_csm-on_z0.99_sac"]
    assert [spec.algo for spec in cells.values()] == ["ddpg", "sac"]
    default = load_sweep({"preset": "test", "tasks": ["circular_track"], "seeds": [0], "out": str(tmp_path)})
    assert [cell_name(s) for s in default.cells().values()] == ["circular_track_csm-on_z0.99"]
    assert "algo" not in next(iter(default.cells().values())).to_dict()  # DDPG cells' pipeline.json unchanged
    with pytest.raises(ValueError, match="'algorithm'"):
        load_sweep({"tasks": ["circular_track"], "seeds": [0], "out": str(tmp_path), "algorithm": ["td3"]})


def test_ddpg_is_still_what_train_builds_by_default(tmp_path):
    result = train(preset_config("test", epochs=0), tmp_path / "ddpg", seed=0, quiet=True)
    assert isinstance(result.agent, DDPG) and "E" not in read_log(tmp_path / "ddpg")[0]
    assert "algo" not in json.loads((tmp_path / "ddpg" / "run.json").read_text())
    assert isinstance(load_run_agent(tmp_path / "ddpg", 0), DDPG)
