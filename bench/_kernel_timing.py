"""CPU time of a Simulation's per-step kernels, by kernel, for bench/kernel_profile.py and
bench/kernel_split_ab.py: each launch of the replayed step is timed by wrapping the
simulation module's ``_Replay.launch`` (the module of whichever checkout built ``sim``)."""

from __future__ import annotations

import time


def time_kernels(sim, replay, steps: int) -> tuple[float, dict]:
    """(CPU s of ``steps`` per-step steps in all, {"pair": s, "particle": s}) for ``sim`` from
    its current state, after one untimed step that compiles and records the per-step launches;
    ``replay``: that simulation module's ``_Replay`` class. The fused path is left off."""
    sim.fuse_steps = False
    sim.step()
    t_k = {"pair": 0.0, "particle": 0.0}
    family = {id(sim.pair_kernel): "pair", id(sim.particle_kernel): "particle"}
    launch = replay.launch

    def timed(rec):
        t = time.process_time()
        launch(rec)
        t_k[family[id(rec.cmd.kernel)]] += time.process_time() - t

    replay.launch = timed
    try:
        t0 = time.process_time()
        for _ in range(steps):
            sim.step()
        total = time.process_time() - t0
    finally:
        replay.launch = launch
    return total, t_k
