"""The DEM run loop: state on a Warp device, the neighbour list, stepping and sampling.

``Simulation`` owns the changing state (positions, half-step and predicted velocities, spins,
contact histories, per-particle ledger). ``step`` advances it; ``sample`` returns the
synchronised state of the last recorded step as NumPy arrays, and raises InstabilityError
when that state is non-finite, a particle has tunnelled through a wall, or particles have
been thrown out of an open top for good (above ``escape_height``). Recorders read samples
(``dem.Sample``) and force records (``dem.ForceSample``) at their own rate; the loop does not
know which exist. On the CPU, the plain steps up to the next record, force record or
neighbour-list rebuild run in one launch of the fused kernel (dem/kernels.py) unless the
launches are split over threads; either way the bits are the same.
"""

from concurrent.futures import ThreadPoolExecutor
import ctypes
import math

import numpy as np
import warp as wp

# nothing here is differentiated: skipping the adjoints halves compile time
wp.set_module_options({"enable_backward": False})

from . import air as AIR
from . import kernels as K
from . import neighbors as NB
from . import warp_init
from .errors import InstabilityError
from .model import Model
from .samples import ForceSample, Sample

# the "few diameters" above the free-flight apex at which a ball over an open top has escaped
ESCAPE_DIAMETERS = 5.0
# steps of the drive table the host fills at once (1024 x 3 doubles: 24 kB)
DRIVE_ROWS = 1024


def _law(p) -> K.Law:
    law = K.Law()
    law.e_eff = p.e_eff
    law.g_eff = p.g_eff
    law.beta = p.beta
    law.mu_s = p.mu_s
    law.mu_r = p.mu_r
    law.ct_ratio = math.sqrt(4.0 * p.g_eff / p.e_eff)
    return law


class Simulation:
    """A DEM run of ``model`` from the given particle positions (m) and velocities (m/s)."""

    def __init__(self, model: Model, positions, velocities=None, spins=None, *, time: float = 0.0):
        self.model = model
        warp_init.init(model.device)
        self.device = wp.get_device(model.device)
        n = model.count
        self.n = n
        self.dt = model.time_step
        pos = np.ascontiguousarray(np.asarray(positions, dtype=np.float64).reshape(n, 3))
        vel = np.zeros((n, 3)) if velocities is None else np.asarray(velocities, np.float64).reshape(n, 3)
        spin = np.zeros((n, 3)) if spins is None else np.asarray(spins, np.float64).reshape(n, 3)
        dev = self.device
        arr = lambda a, dt=wp.vec3d: wp.array(np.ascontiguousarray(a), dtype=dt, device=dev)
        self.x, self.v, self.w = arr(pos), arr(vel), arr(spin)
        self.v_pred, self.w_pred = arr(vel), arr(spin)  # predicted v*, ω* of the next force evaluation
        self.radius = arr(model.radius, wp.float64)
        self.mass = arr(model.mass, wp.float64)
        self.ids = arr(np.arange(n, dtype=np.int32), wp.int32)
        self.whist = wp.zeros((n, 3), dtype=wp.vec4d, device=dev)  # wall springs: displacement, S_t
        self.wmask = wp.zeros(n, dtype=wp.int32, device=dev)  # walls touched at the last step
        self.ledger = wp.zeros(n, dtype=K.ledger_vec, device=dev)
        self.ledger_sync = wp.zeros(n, dtype=K.ledger_vec, device=dev)
        self.x_build = wp.zeros(n, dtype=wp.vec3d, device=dev)
        self.x_sync = wp.zeros(n, dtype=wp.vec3d, device=dev)
        self.v_sync = wp.zeros(n, dtype=wp.vec3d, device=dev)
        self.w_sync = wp.zeros(n, dtype=wp.vec3d, device=dev)
        self.f_wall = wp.zeros((n, 3), dtype=wp.vec3d, device=dev)
        self.e_wall = wp.zeros(n, dtype=wp.float64, device=dev)
        self.f_contact = wp.zeros(n, dtype=wp.vec3d, device=dev)
        self.rebuild_flag = wp.zeros(1, dtype=wp.int32, device=dev)
        self.touched = wp.zeros(n, dtype=wp.int32, device=dev)  # in contact with a particle this step
        self.heat = bool(model.heat)
        self.air = model.air_drag != "off"
        self.pair_kernel, self.particle_kernel, self.advance_kernel = K.step_kernels(self.heat, self.air)
        # the air's law and each particle's packing fraction (set at each rebuild); off, a
        # placeholder the kernels never read
        self.air_law = AIR.air_params(model.air_drag if self.air else "di_felice", model.air_density,
                                      model.air_viscosity)
        self.phi = wp.zeros(n if self.air else 1, dtype=wp.float64, device=dev)
        self._reach_xy = None  # the packing-fraction grid's cross-section weights (fixed)
        # what the host tells a launch (K.CTRL_*) and where the container is at each step: the
        # packed launches point at these arrays, so nothing is re-packed between rebuilds
        self.ctrl = wp.zeros(K.NCTRL, dtype=wp.int32, device=dev)
        self.drive_table = wp.zeros((DRIVE_ROWS, 3), dtype=wp.float64, device=dev)
        self._ctrl_host = np.zeros(K.NCTRL, dtype=np.int32)
        # on the CPU the host writes and reads them through NumPy views of their memory
        self._ctrl_view = self.ctrl.numpy() if self.device.is_cpu else None
        self._table_view = self.drive_table.numpy() if self.device.is_cpu else None
        self._table_start = -1  # step of the drive table's first row (-1: not filled)
        hn = n if self.heat else 1  # without heat the arrays are placeholders, never touched
        self.heat_particle = wp.zeros(hn, dtype=wp.float64, device=dev)
        self.heat_wall = wp.zeros((hn, 3), dtype=wp.float64, device=dev)
        self.pair_start = wp.zeros(n + 1, dtype=wp.int32, device=dev)
        self.j_start = wp.zeros(n + 1, dtype=wp.int32, device=dev)
        self._alloc_pairs(0)
        self.pp_law, self.pw_law = _law(model.pp), _law(model.pw)
        self.walls = K.Walls()  # fixed geometry: the drive table says where the container is
        self.walls.height = model.container.inner_height
        self.walls.radius = model.container.inner_radius
        self.walls.lid = int(model.container.lid)
        self.step_count = 0
        self.t0 = float(time)
        self.first = 1
        self.rebuilds = 0
        self.threads = max(1, int(model.threads)) if self.device.is_cpu else 1
        self._pool = ThreadPoolExecutor(self.threads - 1) if self.threads > 1 else None
        self.fuse_steps = True
        self._fused = False  # whether the packed launch is the fused kernel's (set by _commands)
        # on a GPU reading the flag costs a transfer, so look ahead and check less often
        self.check_every = 1 if self.device.is_cpu else 10
        self._synced_step = -1
        self._flag_view = None
        self._force_views = {}  # on the CPU: name -> (array, its NumPy view), see _forces
        self._cmds = None
        self._sample = None
        if n:
            self.rebuild()

    # ------------------------------------------------------------ checkpoints
    _STATE_SCALARS = ("step_count", "t0", "first", "rebuilds", "npairs", "cap", "_synced_step")

    # rewritten before they are read: the per-pair force records for every contact at each
    # step, the control array and the drive table before each launch; the air grid's fixed
    # cross-section weights are computed again by the first rebuild that needs them
    _TRANSIENT_ARRAYS = ("p_f", "ctrl", "drive_table", "_reach_xy")

    def state(self) -> dict:
        """Everything the next steps depend on, as NumPy copies: ``restore`` continues bit for bit."""
        out = {k: getattr(self, k) for k in self._STATE_SCALARS}
        out["arrays"] = {k: a.numpy().copy() for k, a in vars(self).items()
                         if isinstance(a, wp.array) and k not in self._TRANSIENT_ARRAYS}
        return out

    def restore(self, state: dict):
        """Continue from ``state()`` of a Simulation of the same model."""
        arrays = state["arrays"]
        if arrays["x"].shape[0] != self.n:
            raise ValueError(f"checkpoint holds {arrays['x'].shape[0]} particles, the model {self.n}")
        for k in self._STATE_SCALARS:
            setattr(self, k, state[k])
        for k, a in arrays.items():
            if k in ("ledger", "ledger_sync") and a.shape[-1] < K.NLEDGER:
                # a checkpoint from before the ledger's last columns (AIR_DRAG): they were zero
                a = np.pad(a, ((0, 0), (0, K.NLEDGER - a.shape[-1])))
            setattr(self, k, wp.array(a, dtype=getattr(self, k).dtype, device=self.device))
        self.p_f = wp.zeros(self.cap, dtype=K.pair_vec, device=self.device)
        self._cmds = None   # the packed launches point at the old arrays
        self._flag_view = None
        self._force_views = {}
        self._sample = None
        self._table_start = -1  # the table's rows were for the old step count

    @property
    def fuse_steps(self) -> bool:
        """Whether the fused kernel may run (see ``_commands``). False: every step launches the
        pair and particle kernels, which bench/dem_throughput.py times apart; same bits."""
        return self._fuse_steps

    @fuse_steps.setter
    def fuse_steps(self, on: bool):
        self._fuse_steps = bool(on)
        self._cmds = None

    # ------------------------------------------------------------------ time
    @property
    def time(self) -> float:
        return self.t0 + self.step_count * self.dt

    # ------------------------------------------------------------ pair list
    def _alloc_pairs(self, cap: int):
        dev = self.device
        self.cap = cap
        self.npairs = 0
        self.pair_i = wp.zeros(cap, dtype=wp.int32, device=dev)
        self.pair_j = wp.zeros(cap, dtype=wp.int32, device=dev)
        self.hist = wp.zeros(cap, dtype=wp.vec4d, device=dev)  # springs: displacement, S_t
        self.p_f = wp.zeros(cap, dtype=K.pair_vec, device=dev)  # per-pair record, see kernels.py
        self.p_on = wp.zeros(cap, dtype=wp.int32, device=dev)  # 1 while the pair is in contact
        self.p_heat = wp.zeros(cap if self.model.heat else 1, dtype=wp.float64, device=dev)
        self.p_energy = wp.zeros(cap, dtype=wp.float64, device=dev)
        self.j_keys = wp.zeros(2 * cap, dtype=wp.int32, device=dev)
        self.j_pairs = wp.zeros(2 * cap, dtype=wp.int32, device=dev)

    def _grid(self):
        m = self.model
        h = 2.0 * float(m.radius.max()) + m.skin
        rc, hc = m.container.inner_radius, m.container.inner_height
        zb = m.drive.position(self.time)
        origin = wp.vec3d(-rc - h, -rc - h, zb - h)
        nxy = int(math.ceil((2 * rc + 2 * h) / h))
        nz = int(math.ceil((hc + 2 * h) / h))
        return origin, 1.0 / h, wp.vec3i(nxy, nxy, nz), nxy * nxy * nz

    def rebuild(self):
        """Sort particles by cell, rebuild the pair list and carry spring histories over."""
        self._cmds = None  # the arrays are re-allocated and re-ordered
        n, dev = self.n, self.device
        origin, inv_h, dims, ncell = self._grid()
        keys = wp.zeros(2 * n, dtype=wp.int32, device=dev)
        vals = wp.zeros(2 * n, dtype=wp.int32, device=dev)
        wp.launch(NB.cell_keys, n, inputs=[self.x, origin, inv_h, dims, keys, vals], device=dev)
        wp.utils.radix_sort_pairs(keys, vals, n)
        perm = vals[:n]
        self._permute(perm)
        cstart = wp.zeros(ncell, dtype=wp.int32, device=dev)
        cend = wp.zeros(ncell, dtype=wp.int32, device=dev)
        wp.launch(NB.cell_bounds, n, inputs=[keys, n, cstart, cend], device=dev)
        if self.air:
            self._packing_fraction(cstart, cend, dims, origin, 1.0 / inv_h)
        counts = wp.zeros(n + 1, dtype=wp.int32, device=dev)
        starts = wp.zeros(n + 1, dtype=wp.int32, device=dev)
        skin = wp.float64(self.model.skin)
        old = (self.pair_start, self.pair_j, self.hist)
        args = [self.x, self.radius, keys, cstart, cend, dims, skin]
        tail = [self.pair_i, self.pair_j, perm, old[0], old[1], old[2], self.hist]
        wp.launch(NB.build_pairs, n, inputs=args + [0, counts, starts] + tail, device=dev)
        wp.utils.array_scan(counts, starts, inclusive=False)
        total = int(starts.numpy()[n])
        old_start, old_j, old_hist = old
        if total > self.cap:
            self._alloc_pairs(int(total * 1.3) + 16)
        else:  # the old arrays are read while the new ones are written: copy them
            old_j, old_hist = wp.clone(old_j), wp.clone(old_hist)
        self.npairs = total
        tail = [self.pair_i, self.pair_j, perm, old_start, old_j, old_hist, self.hist]
        wp.launch(NB.build_pairs, n, inputs=args + [1, counts, starts] + tail, device=dev)
        self.pair_start = starts
        # every new slot takes the clearing path once; the pair kernel then sets the flag
        self.p_on.fill_(1)
        # incidence of each particle as second body, in a deterministic (stable-sorted) order
        jk, jp = self.j_keys, self.j_pairs
        if total:
            wp.copy(jk, self.pair_j, count=total)
            wp.launch(_iota, total, inputs=[jp], device=dev)
            wp.utils.radix_sort_pairs(jk, jp, total)
        self.j_start.zero_()
        if total:
            wp.launch(NB.csr_bounds, total, inputs=[jk, total, self.j_start], device=dev)
        wp.copy(self.x_build, self.x)
        self.rebuild_flag.zero_()
        self.rebuilds += 1

    def _packing_fraction(self, cstart, cend, dims, origin, h):
        """Each particle's packing fraction for the air drag, on a coarse grid over the list's
        cells (dem/air.py)."""
        m, dev = self.model, self.device
        c = m.container
        nodes = wp.vec3i(*(int(d) // AIR.NODE_CELLS + 2 for d in dims))
        count = nodes[0] * nodes[1] * nodes[2]
        inset = AIR.WALL_INSET * float(m.radius.mean())
        if self._reach_xy is None:  # the grid's x and y stay put: only z moves with the container
            self._reach_xy = wp.zeros(nodes[0] * nodes[1], dtype=wp.float64, device=dev)
            wp.launch(AIR.node_reach_xy, nodes[0] * nodes[1], inputs=[
                origin, h, AIR.NODE_CELLS, nodes, c.inner_radius, inset, self._reach_xy], device=dev)
        solid = wp.zeros(count, dtype=wp.float64, device=dev)
        reach = wp.zeros(count, dtype=wp.float64, device=dev)
        wp.launch(AIR.node_volumes, count, inputs=[
            self.x, self.radius, cstart, cend, dims, origin, h, AIR.NODE_CELLS, nodes, m.drive.position(self.time),
            c.inner_height, int(c.lid), inset, self._reach_xy, solid, reach], device=dev)
        wp.launch(AIR.packing_fraction, self.n, inputs=[self.x, self.radius, origin, h, AIR.NODE_CELLS, nodes, solid, reach,
                                                        self.phi], device=dev)

    def packing_fraction(self) -> np.ndarray:
        """The packing fraction the air drag uses now, in original particle order (None without air)."""
        if not self.air:
            return None
        return self.phi.numpy()[np.argsort(self.ids.numpy())]

    def _permute(self, perm):
        n, dev = self.n, self.device
        for name in ("x", "v", "w", "v_pred", "w_pred"):
            src = getattr(self, name)
            dst = wp.empty_like(src)
            wp.launch(NB.gather_vec3, n, inputs=[src, perm, dst], device=dev)
            setattr(self, name, dst)
        for name in ("radius", "mass"):
            src = getattr(self, name)
            dst = wp.empty_like(src)
            wp.launch(NB.gather_f64, n, inputs=[src, perm, dst], device=dev)
            setattr(self, name, dst)
        for name in ("ids", "wmask"):
            src = getattr(self, name)
            dst = wp.empty_like(src)
            wp.launch(NB.gather_i32, n, inputs=[src, perm, dst], device=dev)
            setattr(self, name, dst)
        wh = wp.empty_like(self.whist)
        wp.launch(NB.gather_rows_vec4, (n, 3), inputs=[self.whist, perm, wh], device=dev)
        self.whist = wh
        for name in ("ledger", "ledger_sync"):
            src = getattr(self, name)
            dst = wp.empty_like(src)
            wp.launch(_gather_ledger, n, inputs=[src, perm, dst], device=dev)
            setattr(self, name, dst)
        if self.heat:
            dst = wp.empty_like(self.heat_particle)
            wp.launch(NB.gather_f64, n, inputs=[self.heat_particle, perm, dst], device=dev)
            self.heat_particle = dst
            dst = wp.empty_like(self.heat_wall)
            wp.launch(NB.gather_rows_f64, (n, 3), inputs=[self.heat_wall, perm, dst], device=dev)
            self.heat_wall = dst

    # ------------------------------------------------------------ stepping
    # Measured on the 2-core CPU (bench/thread_scaling.py, docs/performance_threads.md, three
    # runs at different loads): two threads lose on 2000 shaken balls (0.66-0.86x: the two
    # hand-offs a step cost more than half of its ~140 µs saves), are even to 1.46x at 4000 and
    # 1.21-1.51x at 8000, and give 1.35-1.78x on the paper's 17k bed (states a, e); so a bed
    # is split over the threads from this many particles (its pairs with it)
    SPLIT_MIN = 8192
    # below this many particles one thread takes its plain steps in the fused kernel (6-8
    # against 10-13 µs a step at 10 balls, 56-70 against 61-76 at 300: it saves the per-step
    # Python); from here the per-step range launches are as fast or faster (224-234 against
    # 243-284 µs at 2000, and about 1040 against 1190 on the paper's 17k bed)
    FUSE_BELOW = 1000

    def _commands(self):
        """Launches with their arguments packed once per neighbour-list build.

        Packing ~40 arguments costs more than a small step's kernels, and the arrays only
        change at a rebuild; what changes from step to step goes through ``ctrl`` and the
        drive table, so a step only writes a few numbers and launches. On the CPU a bed of
        fewer than FUSE_BELOW particles on one thread takes its steps in the fused kernel, any
        number per launch; otherwise the pair and particle kernels are launched per step, each
        as one launch per range (one range, or one per thread from SPLIT_MIN particles), the
        ranges run at once on the threads (Warp releases the GIL).
        """
        if self._cmds is not None:
            return self._cmds
        m, dt = self.model, self.dt
        split = self._pool is not None and self.n >= self.SPLIT_MIN
        self._fused = self.device.is_cpu and self.fuse_steps and not split and self.n < self.FUSE_BELOW
        pair_inputs = [
            self.pair_i, self.pair_j, self.x, self.v, self.w, self.v_pred, self.w_pred, self.radius,
            self.mass, self.pp_law, dt, self.hist, self.p_f, self.p_energy, self.p_on,
            self.p_heat, self.touched]
        particle_inputs = [
            self.x, self.v, self.w, self.v_pred, self.w_pred, self.radius, self.mass, self.pair_start,
            self.j_start, self.j_pairs, self.p_f, self.p_on,
            self.walls, self.pw_law, self.whist, self.wmask, m.gravity, dt, self.pp_law.mu_r, self.x_build,
            0.5 * m.skin, (self.check_every - 1) * dt, self.rebuild_flag, self.ledger,
            self.ledger_sync, self.x_sync, self.v_sync, self.w_sync, self.f_wall, self.e_wall, self.f_contact,
            self.p_heat, m.heat_share_pp, m.heat_share_pw, self.heat_particle, self.heat_wall, self.touched,
            self.air_law, self.phi]
        control = [self.ctrl, self.drive_table]
        if self._fused:  # the fused kernel takes both kernels' arguments, by name
            by_name = {"npairs": self.npairs, "n": self.n, "ctrl": self.ctrl, "drive": self.drive_table}
            for kernel, inputs, law in ((self.particle_kernel, particle_inputs, "pw_law"),
                                        (self.pair_kernel, pair_inputs, "pp_law")):
                names = [a.label for a in kernel.adj.args][3:3 + len(inputs)]  # after offset, per, end
                by_name.update({law if k == "law" else k: v for k, v in zip(names, inputs)})
            inputs = [by_name[a.label] for a in self.advance_kernel.adj.args]
            self._cmds = [_replay(wp.launch(self.advance_kernel, 1, inputs=inputs, device=self.device,
                                            record_cmd=True))]
        else:
            parts = self.threads if split else 1
            self._cmds = (self._ranges(self.pair_kernel, self._even(self.npairs, parts), pair_inputs + control[:1]),
                          self._ranges(self.particle_kernel, self._by_work(parts), particle_inputs + control))
        return self._cmds

    # a particle's own work (walls, kicks, drift, ledger) in gathered pair records, for the
    # split by work: a particle's cost grows with its pairs, so ranges of equal count are uneven
    # where contacts crowd one part of the bed; on state a's bed it changed nothing the
    # machine's scatter lets one see (two threads 1.70-1.73x before, 1.35-1.77x after)
    PARTICLE_WORK = 4

    @staticmethod
    def _even(count: int, parts: int) -> list[int]:
        """Bounds of ``parts`` ranges of equal count over [0, count)."""
        chunk = max(1, -(-count // parts))
        return [*range(0, count, chunk), count]

    def _by_work(self, parts: int) -> list[int]:
        """Bounds of ``parts`` particle ranges of about equal work: each particle gathers its
        pair records as first and as second body besides its own PARTICLE_WORK."""
        if parts == 1 or self.n == 0:
            return [0, self.n]
        work = (self.pair_start.numpy()[: self.n + 1] + self.j_start.numpy()[: self.n + 1]
                + self.PARTICLE_WORK * np.arange(self.n + 1))
        cuts = np.searchsorted(work, work[-1] * np.arange(1, parts) / parts)
        return [0, *(int(c) for c in cuts), self.n]  # _ranges skips the empty ones

    def _ranges(self, kernel, bounds, inputs):
        count = bounds[-1]
        if count == 0:
            return []
        if not self.device.is_cpu:  # one item per GPU thread
            return [_replay(wp.launch(kernel, count, inputs=[0, 1, count] + inputs, device=self.device,
                                      record_cmd=True))]
        # one task per range, looping over it (kernels.py: a task per item costs as much again)
        return [_replay(wp.launch(kernel, 1, inputs=[a, b - a, b] + inputs, device=self.device, record_cmd=True))
                for a, b in zip(bounds[:-1], bounds[1:]) if b > a]

    def _run(self, cmds):
        if len(cmds) > 1:  # the last range runs on this thread: one hand-off fewer per launch
            futures = [self._pool.submit(c.launch) for c in cmds[:-1]]
            cmds[-1].launch()
            for f in futures:
                f.result()
        elif cmds:
            cmds[0].launch()

    def _drive_row(self, step: int, k: int) -> int:
        """Row of the drive table that holds step ``step``, refilling the table from there when
        steps step .. step + k - 1 are not all in it. Each row is what the container does at
        that step, computed as the per-step code always did (so the bits are the same)."""
        start = self._table_start
        if start < 0 or step < start or step + k > start + DRIVE_ROWS:
            d, dt, t0 = self.model.drive, self.dt, self.t0
            rows = []
            for s in range(step, step + DRIVE_ROWS):
                t = t0 + s * dt
                z = d.position(t)
                rows.append((z, d.velocity(t), (z - d.position(t - dt)) / dt))
            table = np.array(rows, dtype=np.float64)
            if self._table_view is not None:
                self._table_view[:] = table
            else:
                self.drive_table.assign(table)
            self._table_start = start = step
        return step - start

    def _advance(self, k: int, record: bool, on_forces) -> int:
        """Take up to k steps, recording (``record``) and handing out forces (``on_forces``) at
        the last; fewer only when a step asks for a list rebuild (it is then rebuilt). Returns
        the steps taken."""
        sc = self.step_count
        rec = (K.RECORD_SAMPLE if record else 0) | (K.RECORD_FORCES if on_forces is not None else 0)
        c = self._ctrl_host
        c[K.CTRL_STEPS], c[K.CTRL_FIRST], c[K.CTRL_RECORD] = k, self.first, rec
        c[K.CTRL_ROW] = self._drive_row(sc, k)
        cmds = self._commands()
        if self._ctrl_view is not None:
            self._ctrl_view[:] = c
        else:
            self.ctrl.assign(c)
        if self._fused:
            if self.n:
                cmds[0].launch()
                done = int(self._ctrl_view[K.CTRL_DONE])
            else:
                done = k
        else:
            assert k == 1, "the per-step kernels take one step per launch"
            self._run(cmds[0])
            self._run(cmds[1])
            done = 1
        last = sc + done - 1
        self.step_count = last  # while its forces are handed out, the last step is this step
        if done == k:
            if record:
                self._synced_step = last
                self._sample = None
            if on_forces is not None:
                on_forces(self._forces(self.time))
        self.first = 0
        self.step_count = last + 1
        if self.n and self.step_count % self.check_every == 0 and self._rebuild_requested():
            if record and done == k:  # the synchronised arrays are in the pre-rebuild order
                self._sample = self._take_sample()
            self.rebuild()
        return done

    def step(self, record: bool = False, on_forces=None):
        """Advance one time step; with ``record`` the synchronised state is kept for ``sample``.

        ``on_forces(forces)`` is called with this step's contact forces (see ``_forces``): the
        kernels then write forces and positions only (kernels.RECORD_FORCES), not the energies and
        the synchronised velocities of a full sample (RECORD_SAMPLE), so sampling forces at an
        acoustic rate costs little.
        """
        self._advance(1, record, on_forces)

    def _rebuild_requested(self) -> bool:
        # on the CPU a NumPy view of the flag is read in place: wp.array.numpy() costs ~0.1 ms,
        # 6 % of a 17k-particle step (restore() drops the view with the array it viewed)
        if not self.device.is_cpu:
            return bool(self.rebuild_flag.numpy()[0])
        if self._flag_view is None:
            self._flag_view = self.rebuild_flag.numpy()
        return bool(self._flag_view[0])

    def run(self, n_steps: int, record_every: int = 0, on_sample=None, force_every: int = 0, on_forces=None):
        """Advance n_steps, calling on_sample(sample) every record_every steps (0: never) and
        on_forces(forces) every force_every steps (0: never).

        The steps up to the next record, force record or list rebuild go in one launch where
        the fused kernel runs (see ``_commands``), one at a time otherwise.
        """
        left = n_steps
        while left > 0:
            sc = self.step_count
            self._commands()  # decides whether the fused kernel runs
            k = left if self._fused else 1
            if record_every > 0:
                k = min(k, (-sc) % record_every + 1)  # up to and including the next recorded step
            if force_every > 0 and on_forces is not None:
                k = min(k, (-sc) % force_every + 1)
            # within the drive table's rows when it holds this step: refilling it ahead of a step
            # that a rebuild then stops short of would compute rows twice
            start = self._table_start
            k = min(k, start + DRIVE_ROWS - sc if 0 <= start <= sc < start + DRIVE_ROWS else DRIVE_ROWS)
            last = sc + k - 1
            rec = record_every > 0 and last % record_every == 0
            frc = on_forces if force_every > 0 and last % force_every == 0 else None
            done = self._advance(k, rec, frc)
            left -= done
            if done == k and rec and on_sample is not None:
                on_sample(self.sample())

    _FORCE_ARRAYS = {"x": "x_sync", "force": "f_contact", "wall_force": "f_wall", "radius": "radius",
                     "mass": "mass", "ids": "ids", "walls_touched": "wmask"}

    def _forces(self, t: float) -> ForceSample:
        """Contact forces at the force evaluation of time t (views: see ForceSample).

        On the CPU the NumPy views are made once per array and kept until a rebuild or a restore
        replaces the array: wp.array.numpy() costs ~0.07 ms, and a sound record asks for seven
        views per sample."""
        if not self.device.is_cpu:
            views = {k: getattr(self, a).numpy() for k, a in self._FORCE_ARRAYS.items()}
        else:
            cache, views = self._force_views, {}
            for k, a in self._FORCE_ARRAYS.items():
                arr = getattr(self, a)
                hit = cache.get(k)
                if hit is None or hit[0] is not arr:
                    hit = cache[k] = (arr, arr.numpy())
                views[k] = hit[1]
        return ForceSample(time=t, container_z=self.model.drive.position(t), **views)

    def quench(self):
        """Set all velocities and spins to zero (packing preparation only: not physical)."""
        for a in (self.v, self.w, self.v_pred, self.w_pred):
            a.zero_()

    # ------------------------------------------------------------ sampling
    def sample(self) -> Sample:
        """Synchronised state of the last recorded step, in original particle order."""
        if self._synced_step < 0:
            raise RuntimeError("no recorded step yet: call step(record=True) first")
        if self._sample is None:
            self._sample = self._take_sample()
        return self._sample

    def _take_sample(self) -> Sample:
        m = self.model
        t = self.t0 + self._synced_step * self.dt
        order = np.argsort(self.ids.numpy())
        x = self.x_sync.numpy()[order]
        v = self.v_sync.numpy()[order]
        w = self.w_sync.numpy()[order]
        mass = m.mass
        inertia = m.inertia
        ledger = self.ledger_sync.numpy()[order]
        f_wall = self.f_wall.numpy()[order]  # (N, 3 walls, 3) force of each wall on each particle
        e_pairs = float(self.p_energy.numpy()[: self.npairs].sum())
        n_contacts = int(self.p_on.numpy()[: self.npairs].sum())
        s = Sample(
            time=t,
            container_z=m.drive.position(t),
            container_v=m.drive.velocity(t),
            container_a=m.drive.acceleration(t),
            x=x, v=v, w=w,
            kinetic_translational=0.5 * float(np.sum(mass * np.einsum("ij,ij->i", v, v))),
            kinetic_rotational=0.5 * float(np.sum(inertia * np.einsum("ij,ij->i", w, w))),
            potential=float(np.sum(mass * m.gravity * x[:, 2])),
            elastic=e_pairs + float(self.e_wall.numpy().sum()),
            ledger_particle=ledger,
            ledger=ledger.sum(axis=0),
            wall_force_on_particles=f_wall,
            contact_force=self.f_contact.numpy()[order],
            bed_force=-f_wall.sum(axis=(0, 1)),
            bed_force_by_wall=-f_wall.sum(axis=0),
            pp_contacts=n_contacts,
            pw_contacts=int((np.abs(f_wall).sum(axis=2) > 0).sum()),
            heat_particle=self.heat_particle.numpy()[order] if self.heat else None,
            heat_wall=self.heat_wall.numpy()[order] if self.heat else None,
        )
        self._check(s)
        return s

    def _check(self, s):
        """Stop with a diagnosis instead of carrying NaNs or escaped particles forward.

        Reads the sample only, so a run that passes its checks steps exactly as without them.
        """
        x, v = s.x, s.v
        bad = ~np.isfinite(x).all(axis=1) | ~np.isfinite(v).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InstabilityError(
                f"non-finite state of particle {i} at t = {s.time:.6g} s (step {self._synced_step}); "
                f"the time step {self.dt:.3g} s is probably too large for the contact stiffness",
                time=s.time, step=self._synced_step)
        self._check_walls(s)
        self._check_open_top(s)

    def _check_walls(self, s):
        """A particle more than one radius through a wall has tunnelled: a numerical failure."""
        x, v = s.x, s.v
        c = self.model.container
        r = np.hypot(x[:, 0], x[:, 1])
        zrel = x[:, 2] - s.container_z
        tol = self.model.radius
        through = {"bottom": zrel < -tol, "side": r > c.inner_radius + tol}
        if c.lid:
            through["lid"] = zrel > c.inner_height + tol
        out = np.logical_or.reduce(list(through.values()))
        if not out.any():
            return
        i = int(np.flatnonzero(out)[0])
        where = ", ".join(f"{int(m.sum())} through the {wall}" for wall, m in through.items() if m.any())
        d = self.model.drive
        raise InstabilityError(
            f"{int(out.sum())} of {self.n} particles left the container ({where}) at t = {s.time:.6g} s "
            f"(step {self._synced_step}): particle {i} at position {x[i].tolist()} m, speed "
            f"{float(np.linalg.norm(v[i])):.3g} m/s (container peak speed {d.amplitude * d.omega:.3g} m/s); "
            f"contacts are too soft or the time step too large (dt = {self.dt:.3g} s)",
            time=s.time, step=self._synced_step)

    def escape_height(self) -> float:
        """Height above the container's bottom beyond which a particle over an open top has left
        for good: the rim, plus what a ball thrown at the container's peak speed A ω can rise,
        (A ω)²/2g, the stroke 2A the rim itself moves, and ESCAPE_DIAMETERS of the largest ball.
        In zero gravity nothing falls back, so there the ball must also be moving up."""
        m = self.model
        d = m.drive
        h = m.container.inner_height + 2.0 * abs(d.amplitude) + ESCAPE_DIAMETERS * 2.0 * float(m.radius.max(initial=0.0))
        if m.gravity > 0:
            h += (d.amplitude * d.omega) ** 2 / (2.0 * m.gravity)
        return h

    def _check_open_top(self, s):
        """Particles thrown out of an open cup: its side wall is modelled as infinitely tall, so
        they would come back after seconds, but a real cup has lost them (and with the whole bed
        in flight the window books no input work). A still container throws nothing out (the
        settle, whose lattice may start above the rim, is not checked)."""
        m = self.model
        d = m.drive
        if m.container.lid or self.n == 0 or d.amplitude * d.omega == 0:
            return
        x, v = s.x, s.v
        zrel = x[:, 2] - s.container_z
        reach = self.escape_height()
        gone = zrel > reach
        if m.gravity <= 0:
            gone &= v[:, 2] > 0
        if not gone.any():
            return
        i = int(np.argmax(np.where(gone, zrel, -np.inf)))
        rim = m.container.inner_height
        raise InstabilityError(
            f"{int(gone.sum())} of {self.n} particles left the open top of the container by t = {s.time:.6g} s "
            f"(step {self._synced_step}): the highest, particle {i}, is {zrel[i] - rim:.3g} m above the rim at "
            f"{v[i, 2]:+.3g} m/s, beyond the {reach - rim:.3g} m a ball thrown at the container's peak speed "
            f"A ω = {d.amplitude * d.omega:.3g} m/s reaches ((A ω)²/2g + 2A + {ESCAPE_DIAMETERS:g} d); "
            "the drive throws balls out of the open cup: close the lid or drive it more gently",
            time=s.time, step=self._synced_step)


class _Replay:
    """A recorded CPU launch whose packed argument struct is built once.

    ``wp.Launch.launch`` on the CPU builds a ctypes struct of the ~45 arguments at every call
    (~20 µs, more than a small step's kernels); the arguments of the step kernels never change
    between rebuilds (what changes goes through ``ctrl`` and the drive table), so the struct is
    built here once and the kernel's entry point called with it, as ``launch`` itself does.
    ctypes releases the GIL for the call, so ranges still run at once on the threads.
    """

    def __init__(self, cmd):
        self.cmd = cmd  # keeps the compiled module loaded
        params = cmd.params
        fields = [(a.label, type(params[1 + i])) for i, a in enumerate(cmd.kernel.adj.args)]
        self._args = type("Args", (ctypes.Structure,), {"_fields_": fields})()
        for i, (name, _) in enumerate(fields):
            setattr(self._args, name, params[1 + i])
        self._bounds = ctypes.byref(params[0])
        self._ref = ctypes.byref(self._args)
        self._forward = cmd.hooks.forward

    def launch(self):
        self._forward(self._bounds, self._ref)


def _replay(cmd):
    """``_Replay(cmd)`` where Warp launches the recorded command that way (a CPU kernel of one
    thread per item, no graph capture), else the command itself."""
    plain = (cmd.device.is_cpu and getattr(cmd, "block_dim", 1) <= 1 and not getattr(cmd, "adjoint", False)
             and getattr(wp._src.context.runtime, "_apic_capture", None) is None)
    try:
        return _Replay(cmd) if plain else cmd
    except AttributeError:  # another Warp's Launch: its own launch works everywhere
        return cmd


@wp.kernel
def _iota(a: wp.array(dtype=wp.int32)):
    i = wp.tid()
    a[i] = i


@wp.kernel
def _gather_ledger(src: wp.array(dtype=K.ledger_vec), perm: wp.array(dtype=wp.int32), dst: wp.array(dtype=K.ledger_vec)):
    k = wp.tid()
    dst[k] = src[perm[k]]
