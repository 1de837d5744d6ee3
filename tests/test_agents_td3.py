"""DDPG's TD3 options (Fujimoto et al. 2018; not in the thesis): twin critics with the smaller target, target
policy smoothing, the delayed actor; their refusals; exact resume; a TD3 pipeline's ticket keeps Q_phi_2."""

import copy
import json

import numpy as np
import pytest
import torch

from trikaya_lite.agents import DDPG, DDPGConfig
from trikaya_lite.fast import accelerate

from test_agents_ddpg import ConstantActor, LinearCritic, fill, make_agent

TD3 = {"twin_critics": True, "target_noise": 0.2, "policy_delay": 2, "update_backend": "torch"}


def test_td3_options_default_off_so_ddpg_is_unchanged():
    c = DDPGConfig()
    assert (c.twin_critics, c.target_noise, c.policy_delay, c.td3) == (False, 0.0, 1, False)
    # the same seed gives the same actor and Q_phi_1 with or without the twin (Q_phi_2 is drawn after them)
    plain, twin = make_agent(seed=3), make_agent(seed=3, twin_critics=True, update_backend="torch")
    for name in ("actor", "critic"):
        for a, b in zip(getattr(plain, name).parameters(), getattr(twin, name).parameters()):
            assert torch.equal(a, b)
    assert plain.critic2 is None and twin.critic2 is not None
    assert not torch.equal(twin.critic.l1.weight, twin.critic2.l1.weight)


@pytest.mark.parametrize(
    "field, value",
    [
        ("target_noise", -0.1),
        ("target_noise", float("nan")),
        ("target_noise_clip", 0.0),
        ("policy_delay", 0),
        ("policy_delay", 1.5),
        ("twin_critics", 1),
    ],
)
def test_bad_td3_values_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        DDPGConfig(**{field: value, "update_backend": "torch"})


def test_td3_has_no_compiled_kernel_and_says_so():
    with pytest.raises(ValueError, match="update_backend must be one of .* got 'compiled'"):
        DDPGConfig(twin_critics=True, update_backend="compiled")
    with pytest.raises(ValueError, match="got 'compiled'"):
        accelerate(make_agent(**TD3), "compiled")
    # 'auto' takes the numpy update whatever the size (the compiled kernel would take a small ticket)
    small = accelerate(make_agent(hidden=(3, 3), **{**TD3, "update_backend": "auto"}))
    assert small.update_kernel == "numpy"


@pytest.mark.slow
def test_td3_in_lockstep_is_each_seeds_plain_td3_run(tmp_path):
    """The stacked numpy update draws seed k's target noise from seed k's target_rng, so K TD3 seeds in lockstep
    are their plain runs: every network (Q_phi_2 and its target too), the logs and the noise stream's state. Within
    test_lockstep.py's tolerances (a stacked matmul may take another BLAS kernel, measured there)."""
    from test_lockstep import assert_logs_close

    from trikaya_lite.agents.ddpg import TD3_OPTIONS
    from trikaya_lite.experiment import preset_config, train
    from trikaya_lite.experiment.lockstep import train_lockstep
    from trikaya_lite.experiment.pipeline import PipelineSpec, check_lockstep

    config = preset_config("test", steps_per_epoch=150, update_backend="auto", **TD3_OPTIONS)  # auto: numpy for TD3
    check_lockstep(PipelineSpec(task="circular_track", preset="test", overrides={**TD3_OPTIONS}))
    seeds = (0, 3)
    lockstep = train_lockstep(config, tmp_path / "lockstep", seeds, quiet=True)
    for seed in seeds:
        plain = train(config, tmp_path / "plain" / f"seed_{seed}", seed=seed, quiet=True)
        ours = lockstep[seed].agent
        assert ours.updates == plain.agent.updates == 300 and ours.network_names == plain.agent.network_names
        for name in ours.network_names:
            for a, b in zip(getattr(ours, name).parameters(), getattr(plain.agent, name).parameters()):
                torch.testing.assert_close(a, b, atol=1e-4, rtol=0, msg=lambda m, n=name: f"seed {seed} {n}: {m}")
        assert ours.target_rng.bit_generator.state == plain.agent.target_rng.bit_generator.state
        assert_logs_close(lockstep[seed].history, plain.history, f"seed {seed}")
    a, b = (lockstep[seed].agent.critic2.l1.weight for seed in seeds)
    assert not torch.equal(a, b)  # the seeds do differ


def batches(agent, n, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        idx = rng.integers(0, len(agent.replay), 32)
        yield {
            k: torch.from_numpy(getattr(agent.replay, k)[idx].copy())
            for k in ("obs", "action", "reward", "next_obs", "terminated")
        }


@pytest.mark.parametrize("hidden", [(9, 9), (100, 100)])
@pytest.mark.parametrize(
    "options",
    [
        TD3,
        {"twin_critics": True},
        {"target_noise": 0.3, "target_noise_clip": 0.2},
        {"policy_delay": 3, "actor_delay": 2},
    ],
)
def test_the_numpy_td3_update_matches_the_torch_one(hidden, options):
    """Seven updates on the same batches and the same target-noise draws: all six networks agree to 1e-6
    (the tolerance of tests/test_agents_fast.py: the same float32 equations, rounded in another order)."""
    torch.set_num_threads(1)
    options = {**options, "update_backend": "torch"}
    reference = make_agent(seed=4, hidden=hidden, batch_size=32, tau=0.05, actor_lr=5e-3, critic_lr=5e-3, **options)
    fill(reference, 300)
    fast = accelerate(copy.deepcopy(reference), "numpy")
    for batch in batches(reference, 7):
        reference.update(batch)
        fast.update({k: v.clone() for k, v in batch.items()})
        assert float(fast.last_losses["critic"]) == pytest.approx(float(reference.last_losses["critic"]), rel=1e-5)
        assert set(fast.last_losses) == set(reference.last_losses)
    for name in reference.network_names:
        for (key, a), b in zip(getattr(reference, name).named_parameters(), getattr(fast, name).parameters()):
            torch.testing.assert_close(b, a, atol=1e-6, rtol=1e-5, msg=f"{name}.{key}")
    # the numpy update's Adam state, written back in torch's format, is the torch optimisers' (both critics')
    expected, got = reference.state_dict(), fast.state_dict()
    for optim in ("actor_optim", "critic_optim"):
        assert sorted(got[optim]["state"]) == sorted(expected[optim]["state"])
        for i, entry in expected[optim]["state"].items():
            for key in ("exp_avg", "exp_avg_sq"):
                torch.testing.assert_close(got[optim]["state"][i][key], entry[key], atol=1e-6, rtol=1e-4)


def test_twin_target_is_the_smaller_of_the_two_target_critics():
    """y = r + gamma (1 - terminated) min_i Q_phi_i'(s_k, pi'(s_k)) (TD3's clipped double Q)."""
    agent = make_agent(gamma=0.9, twin_critics=True, update_backend="torch")
    agent.actor_target, agent.critic_target = ConstantActor(), LinearCritic()

    class Shifted(LinearCritic):
        def forward(self, s, a):
            return super().forward(s, a) - 1.0 + 2.0 * (s[:, 1] > 0.5)  # below Q_1' unless s_1 > 0.5

    agent.critic2_target = Shifted()
    next_obs = torch.tensor([[0.2, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0], [-0.4, 0.1, 0.1, 0.0]])
    reward, terminated = torch.tensor([1.0, 0.5, -2.0]), torch.tensor([0.0, 0.0, 0.0])
    q1 = torch.tensor([0.4, 5.0, -0.6])  # sum(s_k) + s_k0, as in test_bellman_target_on_a_hand_computed_batch
    q2 = torch.tensor([-0.6, 6.0, -1.6])
    expected = reward + 0.9 * torch.minimum(q1, q2)
    torch.testing.assert_close(agent.bellman_target(reward, next_obs, terminated), expected)


def test_target_noise_is_clipped_and_the_action_stays_in_range():
    agent = make_agent(target_noise=0.3, target_noise_clip=0.1, update_backend="torch")
    agent.actor_target = ConstantActor()
    next_obs = torch.tensor([[0.2, 0, 0, 0], [1.9, 0, 0, 0]], dtype=torch.float32).repeat(500, 1)
    action = agent.target_action(next_obs)
    clean = ConstantActor()(next_obs)
    assert (action - clean).abs().max() <= 0.1 + 1e-7 and (action - clean).abs().max() > 0.09  # the clip binds
    assert action.abs().max() <= agent.action_scale  # pi'(s) = 0.95 plus noise is clipped to the action range
    assert not torch.equal(agent.target_action(next_obs), action)  # a fresh draw each call


def test_policy_delay_steps_the_actor_and_the_targets_every_second_update():
    agent = make_agent(policy_delay=2, update_backend="torch")
    fill(agent)
    snapshots = []
    for _ in range(4):
        snapshots.append([p.clone() for p in (*agent.actor.parameters(), *agent.actor_target.parameters())])
        critic_before = [p.clone() for p in agent.critic.parameters()]
        agent.update()
        assert not all(torch.equal(a, b) for a, b in zip(agent.critic.parameters(), critic_before))
    now = [p.clone() for p in (*agent.actor.parameters(), *agent.actor_target.parameters())]
    moved = [not all(torch.equal(a, b) for a, b in zip(snapshots[i], (snapshots + [now])[i + 1])) for i in range(4)]
    assert moved == [True, False, True, False]  # updates 0 and 2 step the actor and the targets; 1 and 3 do not
    assert "actor" in agent.last_losses  # a delayed update still logs the actor's last loss


@pytest.mark.parametrize("backend", ["torch", "numpy"])
def test_td3_checkpoint_and_rng_state_resume_exactly(backend):
    agent = accelerate(make_agent(seed=5, **{**TD3, "update_backend": backend}))
    fill(agent)
    for _ in range(3):
        agent.update()
    # deep copies, as a checkpoint on disk is: torch's Adam.load_state_dict would share the moment tensors
    state, rng = copy.deepcopy(agent.state_dict()), json.loads(json.dumps(agent.rng_state()))
    assert {"critic2", "critic2_target"} <= set(state) and "target_noise" in rng
    resumed = accelerate(DDPG.from_spec(agent.spec()))
    resumed.replay = copy.deepcopy(agent.replay)  # the buffer's content (its sampling stream comes with rng_state)
    resumed.load_state_dict(state)
    resumed.set_rng_state(rng)
    for _ in range(4):
        agent.update()
        resumed.update()
    for name in DDPG.TWIN_NETWORKS:
        for a, b in zip(getattr(agent, name).parameters(), getattr(resumed, name).parameters()):
            assert torch.equal(a, b), name
    with pytest.raises(ValueError, match="'critic2'"):
        make_agent(**TD3).load_state_dict(make_agent().state_dict())
    with pytest.raises(ValueError, match="target_noise"):
        make_agent(**TD3).set_rng_state(make_agent().rng_state())


def test_set_networks_needs_critic2_exactly_with_twin_critics():
    plain, twin = make_agent(), make_agent(**TD3)
    with pytest.raises(ValueError, match="twin_critics"):
        twin.set_networks(twin.actor, twin.critic)
    with pytest.raises(ValueError, match="twin_critics"):
        plain.set_networks(plain.actor, plain.critic, critic2=twin.critic2)


def test_twin_critics_learn_on_one_optimiser_and_stay_apart():
    agent = make_agent(seed=1, **TD3)
    fill(agent)
    before = [p.clone() for p in agent.critic2.parameters()]
    agent.update()
    assert not all(torch.equal(a, b) for a, b in zip(agent.critic2.parameters(), before))
    assert len(agent._polyak_pairs[0]) == 18  # actor, Q_phi_1 and Q_phi_2: 3 weights + 3 biases each
    assert np.isfinite(float(agent.last_losses["critic"]))


@pytest.mark.slow
def test_a_td3_pipeline_prunes_both_critics_and_its_ticket_keeps_q2(tmp_path):
    from trikaya_lite.experiment.pipeline import PipelineSpec, run_pipeline
    from trikaya_lite.experiment.train import load_run_agent

    spec = PipelineSpec(
        task="circular_track",
        preset="test",
        seeds=(0,),
        prune_critic=True,
        hidden=(20, 20),
        overrides={**TD3, "update_backend": "auto"},  # numpy for every branch, the tiny ticket's included
    )
    run_pipeline(spec, tmp_path, quiet=True)
    found = json.loads((tmp_path / "seed_0" / "pruning.json").read_text())
    assert found["critic2_survivors"] is not None
    ticket = load_run_agent(tmp_path / "seed_0" / "ticket", "best")
    assert ticket.config.twin_critics and ticket.critic2 is not None
    assert list(ticket.critic2.hidden) == [len(s) for s in found["critic2_survivors"]]
    assert list(ticket.critic.hidden) == [len(s) for s in found["critic_survivors"]]


def test_the_cli_td3_flag_trains_with_td3s_settings_and_refuses_sac(tmp_path, capsys):
    from trikaya_lite.agents.ddpg import TD3_OPTIONS
    from trikaya_lite.cli import main

    out = tmp_path / "run"
    assert main(["train", "--task", "circular_track", "--preset", "test", "--td3", "--out", str(out), "--quiet"]) == 0
    config = json.loads((out / "run.json").read_text())["config"]
    assert {k: config[k] for k in TD3_OPTIONS} == TD3_OPTIONS and config["update_backend"] == "auto"
    assert main(["train", "--algo", "sac", "--td3", "--preset", "test", "--out", str(tmp_path / "sac")]) == 2
    assert "--td3 changes DDPG" in capsys.readouterr().err
