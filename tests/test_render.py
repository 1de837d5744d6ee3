"""Rendering, one specification for the hockey tasks: ``render()`` gives the engine's view where it has
one (MuJoCo) and the top-down matplotlib drawing otherwise (pymunk), and the picture follows the arm."""

import numpy as np
import pytest

import trikaya_lite as tl
from trikaya_lite.tasks import BACKENDS


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("task, steps", [("planar_hit", 1), ("iiwa_hit", 5)])
def test_render_gives_the_engine_view_or_the_top_down_drawing(task, steps, backend):
    env = tl.make(task, backend=backend, render_mode="rgb_array", seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8 and frame.std() > 10
    drawn = env.unwrapped.render_matplotlib()
    assert drawn.shape == (480, 480, 3) and len(np.unique(drawn.reshape(-1, 3), axis=0)) > 10
    engine = env.unwrapped.physics.render(320, 240)
    if backend == "pymunk":
        assert engine is None and (frame == drawn).all()
    elif engine is None:
        pytest.skip("MuJoCo has no headless GL context here (imported before MUJOCO_GL=egl was set?)")
    else:
        assert engine.shape == (240, 320, 3) and not (frame == drawn).all()
        for _ in range(steps):
            env.step(np.ones(env.action_space.shape))
        assert (env.render() != frame).any()  # the arm moved
    env.close()
