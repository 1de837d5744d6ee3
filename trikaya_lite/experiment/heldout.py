"""The protocol's score of a run (docs/protocol.md, ``score``): its last k epochs' actors on held-out start states.

Training evaluates every epoch on ``reset(seed=eval_seed + i)``; the protocol scores a finished run by each of its
last ``last_k`` epochs' actors (kept by ``train(..., keep_last_actors=k)``) on ``episodes`` start states
``reset(seed=start_seed + i)`` that training never evaluates on, and takes the mean over those k agents. The result
is the run's ``score.json``, a few hundred bytes that a sweep commits with the run's logs (the actors themselves stay
in the run folder)::

    {"protocol_version": 1, "start_seed": 54321, "episodes": 100, "last_k": 5,
     "per_epoch": {"11": {"J": ..., "R": ..., "C_max": ..., "outcomes": {...}}, ...},
     "score": {"J": ..., "R": ..., "C_max": ..., "outcomes": {...}}}
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..fast import VectorManifoldEnv, supports_vector
from ..metrics import compute_metrics, outcome_means
from ..tasks import TASKS
from .evaluate import rollout, rollout_vector
from .protocol import load_protocol

__all__ = ["SCORE_FILE", "heldout_evaluator", "score_run", "read_score"]

SCORE_FILE = "score.json"


def heldout_evaluator(spec, episodes: int, start_seed: int):
    """A function of a policy giving its J, R, C_max and outcome means over the held-out start states (the
    evaluation of Algorithm 4.2), the ``episodes`` side by side where the task can; the env is built once, for
    every kept actor."""
    task = TASKS[spec.task]()
    if episodes > 1 and supports_vector(task, spec.backend):
        venv = VectorManifoldEnv(task, episodes, backend=spec.backend, csm=spec.csm, atacom_rate=spec.atacom_rate)
        run, gamma = (lambda policy: rollout_vector(venv, policy, seed=start_seed)), venv.task.gamma
    else:
        env = spec.make_env()
        run, gamma = (lambda policy: rollout(env, policy, episodes, start_seed)), env.unwrapped.task.gamma

    def evaluate(policy) -> dict:
        records = run(policy)
        m = compute_metrics(records, gamma)
        return {"J": m.J, "R": m.R, "C_max": m.C_max, "outcomes": outcome_means(records)}

    return evaluate


def score_run(out: str | Path, spec, protocol=None) -> dict:
    """The protocol's score of the finished run in ``out`` (trained from the :class:`RunSpec` ``spec`` with
    ``keep_last_actors=protocol.last_k``): every kept actor on the held-out states, and their mean. Written to
    ``out/score.json`` and returned. A run with fewer kept actors than min(k, its epochs) is a ValueError."""
    from .train import kept_actors

    protocol = protocol or load_protocol()
    out = Path(out)
    agents = kept_actors(out)
    wanted = min(protocol.last_k, spec.config.epochs)
    if len(agents) < wanted:
        raise ValueError(f"{out}: {len(agents)} kept actors, the protocol's score needs the last {wanted}")
    evaluate = heldout_evaluator(spec, protocol.episodes, protocol.start_seed)
    per_epoch = {str(epoch): evaluate(agent.frozen_policy()) for epoch, agent in sorted(agents.items())[-wanted:]}
    rows = list(per_epoch.values())
    outcome_keys = sorted(set.intersection(*(set(r["outcomes"]) for r in rows)))
    result = {
        "protocol_version": protocol.version,
        "start_seed": protocol.start_seed,
        "episodes": protocol.episodes,
        "last_k": protocol.last_k,
        "per_epoch": per_epoch,
        "score": {
            **{key: float(np.mean([r[key] for r in rows])) for key in ("J", "R", "C_max")},
            "outcomes": {key: float(np.nanmean([r["outcomes"][key] for r in rows])) for key in outcome_keys},
        },
    }
    (out / SCORE_FILE).write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    return result


def read_score(out: str | Path) -> dict | None:
    """``out/score.json``'s ``score`` mapping, or None when the run was not scored on held-out states."""
    path = Path(out) / SCORE_FILE
    if not path.exists():
        return None
    data = json.loads(path.read_text())
    if not isinstance(data, dict) or not isinstance(data.get("score"), dict):
        raise ValueError(f"{path}: not a held-out score (no 'score' mapping); delete it to score the run again")
    return data["score"]
