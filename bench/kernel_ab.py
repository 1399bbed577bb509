"""Before/after: graindamp's default DEM path (one thread, fused steps) from two checkouts, in
one process, on the same scenes, interleaved in short blocks; CPU time (time.process_time).

The ``dem`` package of each checkout (``--roots``: folders, or git revisions of this checkout,
exported) is copied under its own name
(``dem_ab0``, ``dem_ab1``, ...) so both run side by side. Both start from the same state and,
their kernels giving the same bits, take the same trajectory, so each block of steps is the
same work for both (each round restarts from the state after the warm-up); blocks alternate between them (the order flipped every round) so a change
of the shared machine's load hits both alike. Reported: particle-steps per CPU second of each
and, per round, the ratio to the first checkout. The scenes are those of
bench/dem_throughput.py: the resting 17k lattice, state e (100 Hz, Γ 6) and state a (50 Hz,
Γ 0.8, starting with the cup's velocity) on the settled 17,048-ball bed (``--bed``).

    python bench/kernel_ab.py --roots HEAD~1,. --scenes lattice,e,a --rounds 3

Without ``--roots`` (``make bench``) there is nothing to compare and it only says so.
"""

import argparse
import importlib
import math
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

BED = Path.home() / ".cache" / "graindamp" / "beds" / "0d9f1fab4972b7ea4f94.npz"
# scene: (warm-up steps, steps per block, blocks per round)
SCENES = {"lattice": (300, 100, 2), "e": (5000, 1000, 2), "a": (2000, 250, 2), "lattice136k": (300, 20, 2)}


def load(root, k, tmp):
    name = f"dem_ab{k}"
    if not (Path(root) / "dem").is_dir():  # a git revision of this checkout
        src = Path(tmp) / f"rev{k}"
        src.mkdir()
        here = Path(__file__).resolve().parents[1]
        tar = subprocess.run(["git", "-C", str(here), "archive", root, "dem"], capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=tar, check=True)
        root = src
    shutil.copytree(Path(root) / "dem", Path(tmp) / name, ignore=shutil.ignore_patterns("__pycache__"))
    if tmp not in sys.path:
        sys.path.insert(0, tmp)
    return (importlib.import_module(f"{name}.model"), importlib.import_module(f"{name}.packing"),
            importlib.import_module(f"{name}.simulation"))


def make(pkg, scene, bed):
    M, P, S = pkg
    steel, pmma = M.Elastic(7800.0, 2.06e11, 0.3), M.Elastic(1190.0, 1.204e9, 0.37)
    fr = M.Friction(0.92, 0.3, 0.01)

    def model(n, rc, f=100.0, gamma=6.0):
        return M.build_model(np.full(n, 1e-3), steel, pmma, fr, fr, M.Container(rc, 0.0375, True),
                             M.Drive(f, gamma * 9.79 / (2 * math.pi * f) ** 2), 1e-6, threads=1)

    vz = 0.0
    if scene.startswith("lattice"):
        from dataclasses import replace
        n = 136384 if scene == "lattice136k" else 17048
        m = replace(model(n, 0.036 * math.sqrt(n / 17048)), drive=M.Drive(0.0, 0.0))
        x = P.lattice_positions(n, 1e-3, m.container, 1, spacing=1.0, jitter=0.0)
    else:
        f, gamma = (100.0, 6.0) if scene == "e" else (50.0, 0.8)
        m = model(17048, 0.036, f, gamma)
        with np.load(bed) as fh:
            x = fh["positions"]
        if scene == "a":
            vz = m.drive.velocity(0.0)
    return S.Simulation(m, x, np.tile([0.0, 0.0, vz], (m.count, 1)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--roots", help="comma-separated checkouts or git revisions, the first the reference")
    ap.add_argument("--scenes", default="lattice,e,a")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--bed", default=str(BED))
    args = ap.parse_args()
    if not args.roots:
        print("bench/kernel_ab.py: no --roots given, nothing to compare")
        return
    roots = args.roots.split(",")
    tmp = tempfile.mkdtemp(prefix="kernel_ab-")
    pkgs = [load(r, k, tmp) for k, r in enumerate(roots)]
    for scene in args.scenes.split(","):
        warm, block, blocks = SCENES[scene]
        sims = []
        for pkg in pkgs:
            sim = make(pkg, scene, args.bed)
            sim.run(warm)  # compiles; the lattice compresses into contact
            sims.append((sim, sim.state()))
        rates = [[] for _ in roots]
        for r in range(args.rounds):
            order = list(range(len(roots))) if r % 2 == 0 else list(range(len(roots)))[::-1]
            cpu = [0.0] * len(roots)
            for sim, st in sims:  # every round the same steps from the same state
                sim.restore(st)
                sim.run(1)  # re-packs the launches
            for _ in range(blocks):
                for k in order:
                    t = time.process_time()
                    sims[k][0].run(block)
                    cpu[k] += time.process_time() - t
            for k in range(len(roots)):
                rates[k].append(sims[k][0].n * block * blocks / cpu[k])
            print(f"{scene} round {r}: " + "  ".join(f"{roots[k]} {rates[k][-1]:.3g}" for k in range(len(roots)))
                  + "  ratios " + ", ".join(f"{rates[k][-1] / rates[0][-1]:.3f}" for k in range(1, len(roots))),
                  flush=True)
        x0 = sims[0][0].x.numpy()
        same = all(np.array_equal(x0, s.x.numpy()) for s, _ in sims[1:])
        s0 = sims[0][0]
        contacts = float(s0.p_on.numpy()[: s0.npairs].sum()) / s0.n
        for k in range(1, len(roots)):
            rat = sorted(a / b for a, b in zip(rates[k], rates[0]))
            print(f"{scene}: {roots[k]} / {roots[0]} median {np.median(rat):.3f} (range {rat[0]:.3f}-{rat[-1]:.3f}),"
                  f" {np.median(rates[k]):.3g} vs {np.median(rates[0]):.3g} p-steps/CPU s; positions identical: {same};"
                  f" contacts/p {contacts:.2f} at the end, rebuilds {s0.rebuilds}", flush=True)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
