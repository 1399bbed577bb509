"""Where a step of the dense bed goes: the per-step pair and particle kernels of dem/kernels.py
against variants with one part removed, on the resting 17k lattice, interleaved.

Each variant is dem/kernels.py with a text substitution (``VARIANTS``), loaded as a module of
its own; a Simulation per variant runs the per-step kernels (``fuse_steps`` off) and the CPU
time of each kernel launch is summed (time.process_time). The variants run in rounds, one
block of steps each per round, so a change of machine load hits them alike: compare the
ratios, not the absolute times. A variant's results are wrong by construction; only its time
is read, and every block of steps starts from the state the real kernels reached.

    python bench/kernel_profile.py [--steps 40] [--rounds 7] [--variants base,no_store,...] [--out docs/...]

Writes docs/performance_dem_profile.md (``--out``).
"""

import argparse
import importlib.util
import math
from dataclasses import replace
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import stamp  # noqa: E402
from dem.model import Container, Drive, Elastic, Friction, build_model  # noqa: E402
from dem.packing import lattice_positions  # noqa: E402
from dem.simulation import Simulation  # noqa: E402
from dem import simulation as S  # noqa: E402
from bench._kernel_timing import time_kernels  # noqa: E402

STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
FR = Friction(0.92, 0.3, 0.01)

# (old, new) substitutions of dem/kernels.py's source per variant
VARIANTS = {
    "base": [],
    # the pair kernel without the pair record's store (its sum kept in one double, so the law stays)
    "no_store": [("p_f[p] = pair_vec(c.f_ne + c.f_nd, c.f_nd, c.slip, c.exchange,\n"
                  "                          n[0], n[1], n[2], ft[0], ft[1], ft[2], td[0], td[1], td[2], delta)",
                  "p_energy[p] = c.f_ne + c.f_nd + c.slip + c.exchange + ft[0] + ft[1] + ft[2] + td[0] + td[1] + td[2] + delta")],
    # the pair kernel with a stand-in for the contact law (its inputs still loaded)
    "no_law": [("c = contact_law(delta, n, v_pred, v_half, hist[p], r_eff, m_eff, law, dt)\n        hist[p]",
                "c = Contact()\n        hh = hist[p]\n        c.f_ne = delta * r_eff\n        c.f_nd = m_eff\n"
                "        c.f_ts = v_pred\n        c.f_td = v_half\n        c.spring = hh\n        hist[p]")],
    # the particle kernel without the gather as second body (the scattered reads)
    "no_gather_j": [("for k in range(j_start[i], j_start[i + 1]):", "for k in range(j_start[i], j_start[i]):")],
    # the particle kernel without any gather
    "no_gather": [("for k in range(j_start[i], j_start[i + 1]):", "for k in range(j_start[i], j_start[i]):"),
                  ("for p in range(pair_start[i], pair_start[i + 1]):", "for p in range(pair_start[i], pair_start[i]):")],
    # the particle kernel without the ledger books
    "no_ledger": [("booked = had_pairs != 0 or new_mask != 0", "booked = False")],
    # the particle kernel without the wall loop
    "no_walls": [("if mask != 0 or record != 0 or d_bot > ZERO or d_side > ZERO or d_lid > ZERO:",
                  "if mask < -5:")],
}


def variant_kernels(name, subs, tmp):
    src = (ROOT / "dem" / "kernels.py").read_text()
    for old, new in subs:
        assert old in src, f"{name}: substitution not found: {old[:60]!r}"
        src = src.replace(old, new)
    path = Path(tmp) / f"_kvar_{name}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(f"dem._kvar_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod.step_kernels(False)


def lattice(n=17048):
    rc = 0.036 * math.sqrt(n / 17048)
    m = build_model(np.full(n, 1e-3), STEEL, PMMA, FR, FR, Container(rc, 0.0375, True),
                    Drive(100.0, 6 * 9.79 / (2 * math.pi * 100) ** 2), 1e-6, threads=1)
    m = replace(m, drive=Drive(0.0, 0.0))
    return m, lattice_positions(n, 1e-3, m.container, 1, spacing=1.0, jitter=0.0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance_dem_profile.md"))
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--n", type=int, default=17048)
    args = ap.parse_args()
    names = args.variants.split(",")
    contacts = float("nan")
    head = stamp("bench/kernel_profile.py")
    m, x = lattice(args.n)
    tmp = tempfile.mkdtemp(prefix="kprof-")
    sims = {}
    for name in names:
        sim = Simulation(m, x)
        sim.run(300)  # the lattice compresses into contact, with dem/kernels.py's fused kernel
        if name != "base":
            sim.pair_kernel, sim.particle_kernel, sim.advance_kernel = variant_kernels(name, VARIANTS[name], tmp)
        sim.fuse_steps = False  # drops the packed launches
        t = time.process_time()
        sim.step()  # compiles
        print(f"{name}: compiled/first step {time.process_time() - t:.1f} s CPU, "
              f"{sim.npairs / sim.n:.2f} pairs/p, {sim.p_on.numpy()[:sim.npairs].sum() / sim.n:.2f} contacts/p",
              flush=True)
        sims[name] = (sim, sim.state())
        if name == "base":
            contacts = float(sim.p_on.numpy()[: sim.npairs].sum()) / sim.n
    acc = {k: {"pair": [], "particle": [], "total": []} for k in names}
    for r in range(args.rounds):
        for name in names[r % len(names):] + names[:r % len(names)]:  # each variant first in turn
            sim, st = sims[name]
            sim.restore(st)  # every block from the same state: a variant's wrong forces do not pile up
            tot, t_k = time_kernels(sim, S._Replay, args.steps)
            ps = sim.n * args.steps
            acc[name]["pair"].append(t_k["pair"] / ps * 1e9)
            acc[name]["particle"].append(t_k["particle"] / ps * 1e9)
            acc[name]["total"].append(tot / ps * 1e9)
            print(f"round {r} {name:<12} pair {t_k['pair'] / ps * 1e9:6.0f} ns  particle "
                  f"{t_k['particle'] / ps * 1e9:6.0f} ns  total {tot / ps * 1e9:6.0f} ns per particle-step", flush=True)
    print("\nmedian ns per particle-step (ratio to base):")
    b = {k: float(np.median(v)) for k, v in acc["base"].items()} if "base" in acc else None
    rows = []
    for name in names:
        med = {k: float(np.median(v)) for k, v in acc[name].items()}
        if b is not None:  # ratios to base within each round, then their median
            for k in list(med):
                med[k + "_ratio"] = float(np.median(np.array(acc[name][k]) / np.array(acc["base"][k])))
        rat = "" if b is None else "  (" + ", ".join(f"{k} {med[k + '_ratio']:.2f}" for k in ("pair", "particle", "total")) + ")"
        print(f"{name:<12} pair {med['pair']:6.0f}  particle {med['particle']:6.0f}  total {med['total']:6.0f}{rat}")
        rows.append((name, med))
    if b is not None and args.out:
        write_doc(args.out, head, rows, b, args, sims["base"][0], contacts)


WHAT = {
    "base": "dem/kernels.py as it is",
    "no_store": "pair kernel without the pair record's store",
    "no_law": "pair kernel with a stand-in for the contact law (inputs still loaded)",
    "no_gather_j": "particle kernel without the gather as second body (the scattered reads)",
    "no_gather": "particle kernel without any gather",
    "no_ledger": "particle kernel without the ledger books",
    "no_walls": "particle kernel without the wall loop",
}


def _gather_text(f, d, contacts, part):
    j = part("no_gather_j", "particle")
    return (f"- the gather: {f:.0%} of the particle kernel, {d:.0f} ns"
            + (", of which as second body {:.0%}, {:.0f} ns;".format(*j) if j else ";"))


# how each variant's saving reads in the doc: (variant, the kernel it changes, the sentence)
READING = (
    ("no_law", "pair", lambda f, d, c, part: f"- the contact law: {f:.0%} of the pair kernel, {d:.0f} ns, "
                                           f"{d / c:.0f} ns per contact;"),
    ("no_store", "pair", lambda f, d, c, part: f"- the pair record's store: {f:.0%} of the pair kernel, {d:.0f} ns;"),
    ("no_gather", "particle", _gather_text),
    ("no_ledger", "particle", lambda f, d, c, part: f"- the ledger books: {f:.0%} of the particle kernel, {d:.0f} ns;"),
    ("no_walls", "particle", lambda f, d, c, part: f"- the walls: {f:.0%} of the particle kernel, {d:.0f} ns "
                                                  "(few lattice balls touch one)."),
)


def write_doc(path, head, rows, b, args, sim, contacts):
    pairs = sim.npairs / sim.n
    lines = [
        "# Where a step of the dense bed goes", "",
        f"{head} The resting 17,048-ball HCP lattice of bench/dem_throughput.py (dt 1e-6 s, no drive), "
        f"after 300 steps with the real kernels: {pairs:.2f} listed pairs and {contacts:.2f} contacts per "
        "particle. Each variant is dem/kernels.py with one part removed (`VARIANTS` in the script), "
        f"timed on the per-step kernels (CPU time of each launch), {args.rounds} rounds of "
        f"{args.steps} steps per variant, each variant first in turn, each round from the same state; the "
        "times are medians, the ratios medians of the ratio to `base` within each round. A variant's results are wrong by "
        "construction, only its time is read; the machine is shared, so read the ratios to `base` "
        "within this table, not the absolute times against other pages; the kernel a variant leaves "
        "unchanged shows the noise (its ratio would be 1.00 on a quiet machine). The *total* of a variant whose "
        "wrong forces trigger list rebuilds (no_law) includes them: read its kernel columns only.", "",
        "| variant | what is removed | pair kernel (ns/particle-step) | particle kernel | step total | "
        "pair / base | particle / base |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for name, med in rows:
        lines.append(f"| {name} | {WHAT.get(name, '')} | {med['pair']:.0f} | {med['particle']:.0f} | "
                     f"{med['total']:.0f} | {med['pair_ratio']:.2f} | {med['particle_ratio']:.2f} |")
    med = dict(rows)
    lines += ["", "Read as shares of base's kernels (1 - ratio) and the ns they stand for at base's median:", ""]
    part = lambda name, k: (1.0 - med[name][k + "_ratio"], (1.0 - med[name][k + "_ratio"]) * b[k])
    for name, kernel, text in READING:
        if name in med:
            f, d = part(name, kernel)
            lines.append(text(f, d, contacts, lambda v, k: part(v, k) if v in med else None))
    Path(path).write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
