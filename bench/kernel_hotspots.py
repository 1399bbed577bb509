"""Where the fused DEM step spends its time, line by line of the Warp source: a sampling profile.

The default one-thread path runs every plain step in one launch of the fused kernel
(dem/kernels.py ``advance``), so Python profilers see one call. This script samples the
instruction pointer with ``perf record -e cpu-clock`` (a software clock: no hardware counters
needed, as in a VM) while the kernel runs, and maps each sample through the kernel's object
code to the generated C++ line and from there to the Python statement it was generated from
(Warp writes each statement into the C++ as a comment). The kernel is built for this with line
tables (``-debug-info-kind=line-tables-only``, a module of its own in a fresh kernel cache):
the same source, but not the same machine code to the instruction, so the rate is printed for
both builds and the shares are an approximation of the real build's. A sample lands on the
instruction after the one that held up retirement (a load waiting for memory, a square root),
so a hot line is often the one just after the slow one.

    python bench/kernel_hotspots.py [--scene lattice,a] [--steps 300] [--top 30] [--out docs/...]

Needs ``perf`` and ``objdump`` on PATH (it says so and stops without them). Writes
docs/performance_dem_hotspots.md (``--out``; ``--out ''`` prints only).
"""

from __future__ import annotations

import argparse
import bisect
import collections
import ctypes
import glob
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

LINE_TABLES = "-debug-info-kind=line-tables-only"


def sample(sim, steps, out):
    """perf samples of this process while sim runs the given steps; the fused launch's entry."""
    cmd = sim._commands()[0]
    entry = ctypes.cast(cmd._forward, ctypes.c_void_p).value
    perf = subprocess.Popen(["perf", "record", "-e", "cpu-clock", "-F", "4000", "-p", str(os.getpid()), "-o", out],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)  # perf attaches
    t = time.process_time()
    sim.run(steps)
    cpu = time.process_time() - t
    perf.send_signal(signal.SIGINT)
    perf.wait()
    ips = subprocess.run(["perf", "script", "-i", out, "-F", "ip"], capture_output=True, text=True).stdout.split()
    return entry, [int(ip, 16) for ip in ips], cpu


def statements(cpp: Path):
    """For each line of the generated C++: (C++ function, Python line, Python statement)."""
    out, func, stmt = {}, "?", (0, "")
    for k, line in enumerate(cpp.read_text().splitlines(), 1):
        m = re.match(r"^(?:static|void|extern)\b.*?\b(\w+)\(", line)
        if m:
            name = re.sub(r"^step_kernels__locals__|_\d+$", "", m.group(1))
            func, stmt = re.sub(r"_[0-9a-f]{8}_cpu_\w+$", "", name), (0, "")
        c = re.match(r"\s*// (.*?)\s+<L (\d+)>\s*$", line)
        if c:
            stmt = (int(c.group(2)), c.group(1))
        out[k] = (func, *stmt)
    return out


def attribute(obj: Path, entry_offset_ips, cpp_lines):
    """Samples per (function, Python line, statement) and per function, via objdump's line table."""
    sym = subprocess.run(["objdump", "-t", str(obj)], capture_output=True, text=True).stdout
    fwd = next(int(s.split()[0], 16) for s in sym.splitlines() if s.endswith("_cpu_forward"))
    dis = subprocess.run(["objdump", "-dl", "--inlines", "--no-show-raw-insn", "-j", ".ltext", str(obj)],
                         capture_output=True, text=True).stdout
    # each instruction's location: the innermost line of the generated C++ in its inlining chain
    # (Warp's own headers, inlined into it, are skipped)
    addrs, where, cur, chain = [], [], 0, []
    for line in dis.splitlines():
        m = re.match(r"^(?:inlined by )?(/\S+):(\d+)", line)
        if m:
            chain.append((m.group(1), int(m.group(2))))
            continue
        m = re.match(r"^\s*([0-9a-f]+):\t", line)
        if m:
            if chain:
                cur = next((ln for f, ln in chain if f.endswith(".cpp")), cur)
                chain = []
            addrs.append(int(m.group(1), 16))
            where.append(cur)
    entry, ips = entry_offset_ips
    base = entry - fwd
    by_stmt, by_func, inside = collections.Counter(), collections.Counter(), 0
    for ip in ips:
        off = ip - base
        if not addrs or off < addrs[0] or off > addrs[-1] + 16:
            continue
        inside += 1
        func, lineno, text = cpp_lines.get(where[bisect.bisect_right(addrs, off) - 1], ("?", 0, ""))
        by_stmt[(func, lineno, text)] += 1
        by_func[func] += 1
    return inside, len(ips), by_stmt, by_func


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default="lattice,a", help="scenes of bench/kernel_ab.py (lattice, a, e), comma-separated")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--top", type=int, default=30)
    ap.add_argument("--bed", default=None)
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance_dem_hotspots.md"))
    args = ap.parse_args()
    missing = [t for t in ("perf", "objdump") if shutil.which(t) is None]
    if missing:
        print(f"bench/kernel_hotspots.py: {' and '.join(missing)} not on PATH, nothing measured")
        return
    import warp as wp
    cache = tempfile.mkdtemp(prefix="hotspots-")
    wp.config.kernel_cache_dir = cache
    wp.config.quiet = True
    plain_flags = wp.config.cpu_compiler_flags
    import kernel_ab as AB
    from bench._provenance import stamp
    head = stamp("bench/kernel_hotspots.py", exclude=("docs/performance_dem_hotspots.md",))
    pkg = AB.load(str(ROOT), 0, cache)  # this checkout's dem, as kernel_ab.py imports it
    K = sys.modules[pkg[2].__name__.rsplit(".", 1)[0] + ".kernels"]
    bed = args.bed or str(AB.BED)
    sections = []
    for scene in args.scene.split(","):
        if scene != "lattice" and not Path(bed).exists():
            print(f"bench/kernel_hotspots.py: scene {scene} needs the settled bed {bed} (--bed), skipped")
            continue
        warm = AB.SCENES[scene][0]
        # the real build first (its rate), then the build with line tables (its samples)
        wp.config.cpu_compiler_flags = plain_flags
        K.step_kernels.cache_clear()
        sim = AB.make(pkg, scene, bed)
        sim.run(warm)
        t = time.process_time()
        sim.run(args.steps)
        plain_ns = (time.process_time() - t) / (sim.n * args.steps) * 1e9
        wp.config.cpu_compiler_flags = f"{plain_flags} {LINE_TABLES}"
        K.step_kernels.cache_clear()
        sim = AB.make(pkg, scene, bed)
        sim.run(warm)
        data = str(Path(cache) / "perf.data")
        entry, ips, cpu = sample(sim, args.steps, data)
        lines_ns = cpu / (sim.n * args.steps) * 1e9
        mod = sim._commands()[0].cmd.kernel.module.name
        folder = Path(glob.glob(str(Path(cache) / "*" / f"wp_{mod}_*"))[0])
        inside, total, by_stmt, by_func = attribute(next(folder.glob("*.o")), (entry, ips),
                                                    statements(next(folder.glob("*.cpp"))))
        contacts = float(sim.p_on.numpy()[: sim.npairs].sum()) / sim.n
        print(f"{scene}: {plain_ns:.0f} ns per particle-step (real build), {lines_ns:.0f} (with line tables); "
              f"{inside} of {total} samples in the fused kernel")
        rows = [(c, f, ln, txt) for (f, ln, txt), c in by_stmt.most_common(args.top)]
        for c, f, ln, txt in rows:
            print(f"{c / inside:6.1%}  {f}:{ln}  {txt[:90]}")
        for f, c in by_func.most_common():
            print(f"{c / inside:6.1%}  {f}")
        sections += section(scene, args, plain_ns, lines_ns, inside, total, rows, by_func, sim, contacts)
    if args.out:
        Path(args.out).write_text("\n".join([
            "# Where the fused DEM step spends its time", "",
            f"{head} Options `--scene {args.scene} --steps {args.steps}`: one thread, dt 1e-6 s, the default "
            "fused kernel, the steps after bench/kernel_ab.py's warm-up, sampled by `perf record -e "
            "cpu-clock` (4 kHz). The kernel is sampled as built with line tables, for the mapping to source; "
            "its rate is given next to the real build's, and the shares are an approximation of the real "
            "build's. A sample is booked to the statement of the instruction after the one that held up "
            "retirement: a hot statement often sits just after a slow load or square root. Inlined Warp "
            "functions are booked to themselves (contact_law, roll_down, ...); `advance` is the fused kernel's "
            "own loop, the argument lines of its calls among it.",
            "", *sections]))
        print(f"wrote {args.out}")
    shutil.rmtree(cache, ignore_errors=True)


def section(scene, args, plain_ns, lines_ns, inside, total, rows, by_func, sim, contacts):
    what = {"lattice": "the resting 17,048-ball HCP lattice of bench/dem_throughput.py (no drive)",
            "a": "state a (50 Hz, Γ 0.8) on the settled 17,048-ball bed, starting with the cup's velocity",
            "e": "state e (100 Hz, Γ 6) on the settled 17,048-ball bed"}.get(scene, scene)
    return [
        f"## {what}", "",
        f"{sim.npairs / sim.n:.2f} listed pairs and {contacts:.2f} contacts per particle at the end; "
        f"{inside} of {total} samples fell in the fused kernel; {plain_ns:.0f} ns per particle-step as "
        f"built, {lines_ns:.0f} ns with line tables.", "",
        "| function | share |", "|---|---:|",
        *(f"| {f} | {c / inside:.1%} |" for f, c in by_func.most_common() if c / inside >= 0.005), "",
        f"The {len(rows)} hottest statements (the function, its line in the file that defines it, the "
        "statement's line as Warp wrote it into the C++):", "",
        "| share | function:line | statement |", "|---:|---|---|",
        *(f"| {c / inside:.1%} | {f}:{ln} | `{txt.replace('|', '¦')[:100]}` |" for c, f, ln, txt in rows), ""]


if __name__ == "__main__":
    main()
