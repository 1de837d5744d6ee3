"""The numpy update's Adam and Polyak passes: one compiled loop each against the numpy calls they replaced.

    python benchmarks/elementwise_passes.py                       # [100, 100] and [1024, 1024], 5 rounds
    python benchmarks/elementwise_passes.py --sizes 1024,1024 --rounds 9

``NumpyDDPGUpdate`` (``update_backend='numpy'``) made nine numpy calls for Adam's step of each network and three for
the targets' Polyak step (Eq. 3.10); each call is a pass over all parameters. Now each is one numba loop
(``compiled_update.adam_rows`` / ``polyak_rows``), bit for bit the same numbers (tests/test_agents_fast.py). Per
size this builds one agent (Planar Hit without CSM, whose Table 5.4 Full is [1024, 1024]; thesis preset) and times
whole updates in one process, alternating between the compiled passes and the numpy calls (patched in) round by
round, so that the load of a shared machine falls on both alike. Figures: median over rounds of this thread's CPU
microseconds per update, and the ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from _common import filled_agent, pin_to_one_core

import trikaya_lite as tl
from trikaya_lite.fast import numpy_update


def polyak_as_numpy_calls(self):
    """Eq. 3.10 as three numpy calls (the numpy update's Polyak step before)."""
    scratch = self._online - self._targets
    scratch *= self.tau
    self._targets += scratch


def cpu_us_per_update(agent, updates: int) -> float:
    start = time.thread_time()
    for _ in range(updates):
        agent.update()
    return (time.thread_time() - start) / updates * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sizes",
        nargs="+",
        type=lambda text: tuple(int(n) for n in text.split(",")),
        default=[(100, 100), (1024, 1024)],
    )
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    print(f"machine: {pin_to_one_core()}; load average at start {os.getloadavg()[0]:.2f}")
    env = tl.make("planar_hit", csm=False)
    compiled_adam, compiled_polyak = numpy_update.adam_step, numpy_update.NumpyDDPGUpdate.polyak_step
    modes = {
        "compiled passes": (compiled_adam, compiled_polyak),
        "numpy calls": (numpy_update.adam_step_as_numpy_calls, polyak_as_numpy_calls),
    }
    print(f"{'hidden':<14}{'parameters':>11}{'compiled passes us':>20}{'numpy calls us':>16}{'ratio':>7}")
    for hidden in args.sizes:
        agent = filled_agent(env, hidden, "numpy")
        updates = max(5, int(2e6 / (hidden[0] * hidden[1] + 1e4)))  # ~1-2 s per round
        times = {mode: [] for mode in modes}
        for _ in range(args.rounds):
            for mode, (adam, polyak) in modes.items():
                numpy_update.adam_step, numpy_update.NumpyDDPGUpdate.polyak_step = adam, polyak
                agent.update()  # untimed: the first call after a switch
                times[mode].append(cpu_us_per_update(agent, updates))
        numpy_update.adam_step, numpy_update.NumpyDDPGUpdate.polyak_step = compiled_adam, compiled_polyak
        fast, slow = (statistics.median(times[mode]) for mode in modes)
        parameters = sum(p.numel() for net in (agent.actor, agent.critic) for p in net.parameters())
        print(f"{str(list(hidden)):<14}{parameters:>11,}{fast:>20.0f}{slow:>16.0f}{slow / fast:>7.2f}", flush=True)
    print(
        f"thread CPU us per DDPG update (batch 64), median of {args.rounds} rounds; "
        f"load average at end {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
