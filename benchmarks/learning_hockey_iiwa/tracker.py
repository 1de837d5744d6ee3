import numpy as np
import trikaya_lite as tl
from trikaya_lite.experiment.evaluate import rollout
from trikaya_lite.metrics import compute_metrics

env = tl.make("planar_defend", backend="pymunk")
t = env.unwrapped.task


def tracker(obs, k_p=10.0, k_v=25.0):
    q, dq = t.joints_from_observation(obs)
    puck, vel = t.puck_from_observation(obs)
    ee, J, _ = t.arm.motion(q, dq)
    v_des = k_p * (np.array([-0.6, np.clip(puck[1], -0.4, 0.4)]) - ee)
    nrm = np.hypot(*v_des)
    v_des *= min(1.0, 1.5 / max(nrm, 1e-9))
    return t.cartesian_acceleration(env, obs, k_v * (v_des - J @ dq))


recs = rollout(env, tracker, 25, 777)
m = compute_metrics(recs, 0.99)
print(
    "tracker (-0.6, y_puck): J",
    round(m.J, 1),
    "R",
    round(m.R, 1),
    {k: np.mean([r.outcome[k] for r in recs]) for k in ("hit", "goal_conceded", "bounced", "returned")},
)
