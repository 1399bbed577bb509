"""Before/after by kernel: the per-step pair and particle kernels of two or more checkouts, timed
apart on the same scene, interleaved; and each checkout's fused path (its default).

bench/kernel_ab.py times the default path only; this script says which kernel a change
moved. Each checkout's ``dem`` is imported under its own name as bench/kernel_ab.py does; per
round every checkout runs a block of per-step launches from the same state (CPU time of each
launch, summed per kernel), then a block of fused steps (its CPU time), in an order flipped
every round. Medians per particle-step, and the per-round ratios to the first checkout.

    python bench/kernel_split_ab.py --roots 5d7f324,. [--scene lattice|a|e] [--rounds 5] [--steps 40]

Without ``--roots`` (``make bench``) there is nothing to compare and it only says so.
"""

import argparse
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import kernel_ab as AB  # noqa: E402
from _kernel_timing import time_kernels  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--roots", help="comma-separated checkouts or git revisions, the first the reference")
    ap.add_argument("--scene", default="lattice")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--bed", default=str(AB.BED))
    args = ap.parse_args()
    if not args.roots:  # make bench: nothing to compare
        print("bench/kernel_split_ab.py: no --roots given, nothing to compare")
        return
    roots = args.roots.split(",")
    tmp = tempfile.mkdtemp(prefix="kernel_split-")
    pkgs = [AB.load(r, k, tmp) for k, r in enumerate(roots)]
    warm = AB.SCENES[args.scene][0]
    sims = []
    for pkg in pkgs:
        sim = AB.make(pkg, args.scene, args.bed)
        sim.run(warm)
        sim.fuse_steps = False
        sim.step()  # compiles the per-step kernels
        sim.fuse_steps = True
        sims.append((sim, sim.state(), pkg[2]))
    acc = [{"pair": [], "particle": [], "per-step": [], "fused": []} for _ in roots]
    for r in range(args.rounds):
        order = range(len(roots)) if r % 2 == 0 else reversed(range(len(roots)))
        for k in order:
            sim, st, S = sims[k]
            ps = sim.n * args.steps
            sim.restore(st)
            total, t_k = time_kernels(sim, S._Replay, args.steps)
            acc[k]["per-step"].append(total / ps * 1e9)
            for name in t_k:
                acc[k][name].append(t_k[name] / ps * 1e9)
            sim.restore(st)
            sim.fuse_steps = True
            sim.run(1)
            t0 = time.process_time()
            sim.run(args.steps)
            acc[k]["fused"].append((time.process_time() - t0) / ps * 1e9)
        print(f"round {r}: " + "; ".join(
            f"{roots[k]} " + " ".join(f"{n} {acc[k][n][-1]:.0f}" for n in acc[k]) for k in range(len(roots))), flush=True)
    print(f"\n{args.scene}: median ns per particle-step (median of per-round ratios to {roots[0]}, range)")
    for k, root in enumerate(roots):
        cells = []
        for n, v in acc[k].items():
            rat = np.array(v) / np.array(acc[0][n])
            cells.append(f"{n} {np.median(v):.0f} ({np.median(rat):.3f}, {rat.min():.3f}-{rat.max():.3f})")
        print(f"  {root}: " + "  ".join(cells))
    same = all(np.array_equal(sims[0][0].x.numpy(), s.x.numpy()) for s, _, _ in sims[1:])
    print(f"  positions identical at the end: {same}")


if __name__ == "__main__":
    main()
