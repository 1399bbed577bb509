"""From DEM contact forces to radiated sound: sources, the analytic sum, band energies by path.

Two paths (docs/physics.md §6):

* **particles**: each ball's rigid-body acceleration A = F_contact/m makes it a dipole of
  strength 2πρ₀a³A; its energy spectrum is R_rad(ω)|A(ω)|²/ω² (acoustic.sources, eq. 4).
  Balls are summed incoherently, each ball's own collisions coherently. This is what the
  balls radiate into the interior air; the share of it that reaches the room (through the
  walls' mass law, or the open top) comes from a diffuse-field balance of the interior
  (coupling.stages.sound_ledger, acoustic.interior), which also books the walls' inner faces.
* **wall**: the normal forces of the balls on the wall, summed over patches of
  ``acoustic.wall_patch`` (forces within a patch add coherently, patches incoherently; the modal
  model also takes the friction forces in the wall's plane and where in its patch a force acts),
  drive the wall as a thin plate: ``acoustic.wall_model = "plate"`` (the default where the cup
  does not fit the modal model, coupling.case.resolve) a finite plate
  of each wall's area and loss factor (acoustic.fastpath: drive-point radiation plus the
  reverberant bending field), or ``"infinite_plate"`` (acoustic.plate: the damped infinite
  plate, whose bending waves never return: a lower bound for a closed cup), or ``"modal"``
  (the default; coupling.stages.sound_modal: the patch forces drive the modes of the clamped cup; its flat
  outer faces radiate by the baffled Rayleigh integral, the side through a finite-plate radiation
  efficiency). The plate models hold above
  the wall's first bending mode; below it (a clamped disc's fundamental for bottom and lid, the
  ring frequency for the side: about 2.0 and 4.8 kHz for the paper's 5 mm PMMA cup) the wall
  is stiffness-controlled and its radiation falls as (f/f1)^4. Without this the bed's
  drive-rate reaction forces, which the rigid cup passes to the shaker, would radiate through
  the plates' frequency-flat drive-point term.

The DEM is sampled every ``k`` steps during the analysis window; the records are cut into
segments of ``acoustic.segment`` and Fourier transformed segment by segment, so memory stays
(segment samples × N × 3) whatever the window length.

Softened contacts (dem.stiffness_scale s ≠ 1) last s^(-2/5) times the Hertz time. The
records are therefore compressed in time by c = s^(2/5) with their amplitude divided by c,
which restores each pulse's Hertz duration and keeps its impulse: an isolated impact then
has the spectrum of the real one. On the wall path only impacts are compressed: the loads of
balls held against a wall (the bed's weight and drive-rate reaction) stay on the real clock,
as compressing them would move the drive harmonics up by 1/c into the band where the walls
radiate (coupling.stages.wall_events). The particles path still compresses all of a ball's
acceleration, its slow part included; it carries about 2e-6 of the radiated sound on the
paper's states, through the wall's transmission loss.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import weakref

import numpy as np
import scipy.fft

from acoustic.fastpath import Plate, plate_radiated_energy_spectrum
from acoustic.plate import infinite_plate_radiated_energy_spectrum
from acoustic.sources import sphere_radiation_resistance, band_energies
from acoustic.walls import cup_plates, stiffness_controlled, wall_mode_frequencies
from coupling.case.formulas import SOUND_CFL, sound_sample_every
from coupling.case.materials import case_air
from coupling.output import scalars
from coupling.output.cf import move_numbers
from dem.ledger import WALLS

# the reference quantities of the levels (CF: units "dB" and the level's reference)
P_REF_POWER = "1 pW"        # acoustic.power.P_REF_W
P_REF_PRESSURE = "20 µPa"   # the 20e-6 Pa of the pressure levels below

PATHS = ["particles", "wall"]
# diffuse-field absorption coefficient of the PMMA walls' inner faces (coupling.stages.sound_ledger)
WALL_ABSORPTION = 0.02
CFL = SOUND_CFL  # k-Wave Courant number used by the field windows


def band_labels(edges) -> list[str]:
    e = [f"{x:g}" for x in edges]
    return [f"<{e[0]} Hz"] + [f"{a}-{b} Hz" for a, b in zip(e[:-1], e[1:])] + [f">{e[-1]} Hz"]


@dataclass(frozen=True)
class SoundPlan:
    """How the DEM feeds the sound record: force samples, their interval and the segments."""

    every: int              # DEM steps between force samples
    dt: float               # s, sample interval on the real clock (DEM time / compression)
    compression: float      # real time per DEM time, stiffness_scale ** 0.4 (1 at real stiffness)
    f_nyquist: float        # Hz, 0.5 / dt
    segment_samples: int    # samples per transformed segment


def sample_plan(case, dem_time_step: float) -> SoundPlan:
    """DEM steps between acoustic samples and the (real-time) sample interval.

    The sample interval resolves acoustic.f_max and, for the field method, also satisfies the
    k-Wave CFL bound, so field windows can step the solver once per sample.
    """
    a = case.acoustic
    c = case.dem.stiffness_scale ** 0.4
    every = sound_sample_every(case, dem_time_step * c, case_air(case).acoustic.c)
    dt = every * dem_time_step * c
    return SoundPlan(every=every, dt=dt, compression=c, f_nyquist=0.5 / dt,
                     segment_samples=max(8, int(round(a.segment / dt))))


class WallPatches:
    """Patch index of each particle-wall contact: squares on bottom and lid, arc x height on the side.

    A patch has ``components`` columns in the records (:meth:`wall_forces`, forces of the balls on
    the wall): 1, its normal force (column ``patch``), all the plate models use; or 5 (the modal
    model's): the normal force, the two force components in the face's plane (columns
    ``count + 2 patch`` and ``+ 1``: x and y on bottom and lid, the circumferential θ and the axial z
    on the side); and the first moments of its normal force about the patch's centre along the same
    two in-plane axes, Σ F_n d (columns ``3 count + 2 patch`` and ``+ 1``; d the contact's offset
    from the centre: x − x_c, y − y_c on the discs, R(θ − θ_c), z − z_c on the side), from which a
    force lands where it acts within its patch, to first order (coupling.stages.sound_modal). The
    centres are :attr:`centre` ((x_c, y_c) on the discs, a centre off the disc moved radially onto
    its rim; (θ_c, z_c) on the side)."""

    def __init__(self, inner_radius: float, inner_height: float, patch: float, lid: bool, components: int = 1):
        if components not in (1, 5):
            raise ValueError(f"components must be 1 or 5, got {components}")
        self.R, self.H, self.p, self.lid, self.components = inner_radius, inner_height, patch, lid, components
        self.nb = max(1, math.ceil(2 * inner_radius / patch))
        self.ns = max(1, math.ceil(2 * math.pi * inner_radius / patch))
        self.nz = max(1, math.ceil(inner_height / patch))
        self.offsets = [0, self.nb * self.nb, self.nb * self.nb + self.ns * self.nz]
        self.count = self.offsets[2] + (self.nb * self.nb if lid else 0)
        self.wall_of = np.zeros(self.count, dtype=int)
        self.wall_of[self.offsets[1]:self.offsets[2]] = 1
        self.wall_of[self.offsets[2]:] = 2
        R, H, p = inner_radius, inner_height, patch
        edge = -R + p * np.arange(self.nb)
        cx = 0.5 * (edge + np.minimum(edge + p, R))
        X, Y = np.meshgrid(cx, cx, indexing="ij")  # flat index ix * nb + iy
        r = np.hypot(X, Y).ravel()
        pull = np.where(r > R, R / np.where(r > 0, r, 1.0), 1.0)
        disc = np.stack([X.ravel() * pull, Y.ravel() * pull], axis=1)
        arc = p * np.arange(self.ns) / R
        zc = p * np.arange(self.nz)
        TH, Z = np.meshgrid(0.5 * (arc + np.minimum(arc + p / R, 2 * math.pi)),
                            0.5 * (zc + np.minimum(zc + p, H)), indexing="ij")  # js * nz + jz
        self.centre = np.concatenate([disc, np.stack([TH.ravel(), Z.ravel()], axis=1)]
                                     + ([disc] if lid else []))

    @property
    def columns(self) -> int:
        """Columns of a record: ``components`` per patch (class doc)."""
        return self.components * self.count

    def normal_forces(self, x, z_container, wall_force):
        """Normal force of each particle on each wall (N, 3) and the patch it presses on (N, 3)."""
        f, patch = self.wall_forces(x, z_container, wall_force, tangential=False)
        return f[..., 0], patch

    def wall_forces(self, x, z_container, wall_force, tangential: bool = True):
        """Force of each particle on each wall and where, (N, 3 walls, components): the normal
        component (out of the cavity: −z on the bottom, +r on the side, +z on the lid) and, with 5
        components, the two in the face's plane (x, y on bottom and lid; θ, z on the side) and the
        normal force's two moments about the patch centre (class doc; zero with
        ``tangential=False``), and the patch it presses on (N, 3).

        ``wall_force``: the force of each wall on each particle (dem.samples.ForceSample), whose
        reaction the wall feels. ``z_container``: the container's displacement (m), one for all
        rows or one per row (rows of several samples at once)."""
        rel_z = x[:, 2] - z_container
        r = np.hypot(x[:, 0], x[:, 1])
        safe = np.where(r > 0, r, 1.0)
        f = np.zeros((len(x), 3, self.components))
        f[:, 0, 0] = wall_force[:, 0, 2]
        f[:, 1, 0] = -(wall_force[:, 1, 0] * x[:, 0] + wall_force[:, 1, 1] * x[:, 1]) / safe
        f[:, 2, 0] = -wall_force[:, 2, 2]
        clip = lambda v, n: np.clip(v, 0, n - 1)
        ix = clip(np.floor((x[:, 0] + self.R) / self.p).astype(int), self.nb)
        iy = clip(np.floor((x[:, 1] + self.R) / self.p).astype(int), self.nb)
        theta = np.mod(np.arctan2(x[:, 1], x[:, 0]), 2 * math.pi)
        js = clip(np.floor(theta * self.R / self.p).astype(int), self.ns)
        jz = clip(np.floor(rel_z / self.p).astype(int), self.nz)
        flat = ix * self.nb + iy
        patch = np.stack([flat, self.offsets[1] + js * self.nz + jz,
                          self.offsets[2] + flat if self.lid else np.zeros_like(flat)], axis=1)
        if tangential and self.components == 5:
            ex, ey = np.where(r > 0, x[:, 0] / safe, 1.0), np.where(r > 0, x[:, 1] / safe, 0.0)
            f[:, 0, 1:3] = -wall_force[:, 0, :2]
            f[:, 1, 1] = -(wall_force[:, 1, 1] * ex - wall_force[:, 1, 0] * ey)
            f[:, 1, 2] = -wall_force[:, 1, 2]
            f[:, 2, 1:3] = -wall_force[:, 2, :2]
            disc = x[:, None, :2] - self.centre[patch[:, [0, 2]]]          # (N, 2 discs, 2)
            side_c = self.centre[patch[:, 1]]
            side = np.stack([self.R * (np.mod(theta - side_c[:, 0] + math.pi, 2 * math.pi) - math.pi),
                             rel_z - side_c[:, 1]], axis=1)
            f[:, 0, 3:] = f[:, 0, :1] * disc[:, 0]
            f[:, 1, 3:] = f[:, 1, :1] * side
            f[:, 2, 3:] = f[:, 2, :1] * disc[:, 1]
        if not self.lid:
            f[:, 2] = 0.0
        return f, patch

    def contact_columns(self, patch, fn, keys):
        """Flatten (N, 3 walls, components) values, their patches (N, 3) and contact keys (N, 3)
        to the non-zero entries: record columns (class doc), values, and keys with the component
        (contact key × components + component), in row, wall, component order."""
        n, m = self.count, self.components
        col = patch[:, :, None] if m == 1 else np.stack(
            [patch, n + 2 * patch, n + 2 * patch + 1, 3 * n + 2 * patch, 3 * n + 2 * patch + 1], axis=2)
        on = fn != 0.0
        return col[on], fn[on], (keys[:, :, None] * m + np.arange(m))[on]


def wall_plate(case) -> Plate:
    """The container's wall as acoustic takes it: material, thickness and loss factor."""
    wm = case.wall_material
    return Plate(E=wm.youngs_modulus, nu=wm.poisson_ratio, rho=wm.density,
                 h=case.container.wall_thickness, eta=case.acoustic.wall_loss_factor)


HELD_CONTACT_FACTOR = 3.0


def held_contact_threshold(case, factor: float = HELD_CONTACT_FACTOR, v_slow: float = 0.01) -> float:
    """DEM time (s) beyond which a particle-wall contact is held, not an impact: ``factor`` Hertz
    contact times of a ``v_slow`` impact at the run's (softened) stiffness.

    A lone impact at 1 cm/s lasts one such time (durations scale as v^(-1/5)); impacts in a
    bed last longer, as a ball pressed between a wall and a neighbour arriving at once rings
    for several. The factor 3 was set on the paper's states c and e at the fast preset against
    standard fidelity and then checked on state d (docs/held_contacts.md: the wall path's audible
    power +0.2, +1.9, -1.0 dB on c, d, e; factor 1.5 gave -2.5 to -2.0 dB, 5 gave +2.0 to +3.2)."""
    from acoustic.sources import hertz_impact

    pm, wm, s = case.particle_material, case.wall_material, case.dem.stiffness_scale
    hz = hertz_impact(v_slow, 0.5 * case.particles.diameter, pm.density, pm.youngs_modulus * s, pm.poisson_ratio,
                      radius2=np.inf, rho2=np.inf, E2=wm.youngs_modulus * s, nu2=wm.poisson_ratio)
    return factor * hz.t_c


# force samples whose wall contacts are turned into patch forces and sorted into impacts and
# held contacts together: the per-sample NumPy and Python overheads are paid once per block
BLOCK = 64
# each recorder's dem.force_rows.RowWriter (Warp aliases of its segment buffer), kept outside
# the recorder so that a checkpoint holds plain values only; a resumed recorder makes its own
_ROWS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class SoundRecorder:
    """``on_forces`` callback of the DEM: accumulates the energy spectra of both paths.

    ``spectrum`` are one-sided energy densities dE/df (J/Hz) summed over the segments seen so
    far, on the frequency grid ``freq`` (Hz); ``duration`` the DEM time they cover (s). With
    ``acoustic.wall_model = "modal"`` (and ``modal``) ``modal`` holds the cup's modal response
    (coupling.stages.sound_modal), fed every wall segment.

    Each sample's accelerations go into the segment at once (dem.force_rows: one Warp kernel);
    its wall contacts (the rows with a wall force: the bed's boundary) are kept and handled
    ``block`` samples at a time, which
    gives the same numbers, bit for bit, as one at a time (``block = 1``), since every sum is
    taken in the same order. Only ``block = 1`` returns each sample's patch forces from the
    call (the k-Wave windows' sources); otherwise the call returns None.
    """

    def __init__(self, case, dem_time_step: float, separate_held: bool = True, modal: bool = True,
                 block: int = BLOCK):
        self.block = max(1, int(block))
        # the wall contacts of the block's samples not yet handled: (z_c, ids, x, wall force)
        self._pending = []
        self.plan = sample_plan(case, dem_time_step)
        self.dem_dt = dem_time_step
        c = case.container
        # the modal model also takes the forces in the face's plane and where in a patch they act
        self.patches = WallPatches(c.inner_radius, c.inner_height, case.acoustic.wall_patch, c.lid,
                                   components=5 if case.acoustic.wall_model == "modal" else 1)
        self.medium = case_air(case).acoustic
        wall = wall_plate(case)
        self.plates = cup_plates(c.inner_radius, c.inner_height, wall)
        ns = self.plan.segment_samples
        self.accel = None  # (segment samples, N, 3), allocated at the first sample
        self.patch_force = np.zeros((ns, self.patches.columns))  # WallPatches' columns
        self.k = 0
        self.freq = np.fft.rfftfreq(ns, self.plan.dt)
        self.particles = np.zeros_like(self.freq)  # dE/df of the balls' dipoles, J/Hz
        self.wall_model = case.acoustic.wall_model
        self.mode_frequency = wall_mode_frequencies(c.inner_radius, wall)
        self.wall_f2 = np.zeros((len(WALLS), self.freq.size))  # sum over patches and segments of |F(ω)|², N² s²
        self.modal = None
        if self.wall_model == "modal" and modal:  # the k-Wave windows pass False: no modes there
            from coupling.stages.sound_modal import modal_recorder
            self.modal = modal_recorder(case, self.patches, self.plan, self.medium)
        self.wall_calibration = None  # acoustic.wall_field = "calibrate": k-Wave / analytic by octave
        if self.modal is not None and case.acoustic.wall_field == "calibrate":
            from coupling.stages.sound_wall_field import wall_field_calibration
            self.wall_calibration = wall_field_calibration(case, self.patches)
        self.duration = 0.0
        self.segments = 0
        self.radius = None
        # the total normal force on each wall at every sample of the window, on the DEM clock
        # (a buffer grown by doubling; its first _load_n rows are the record): the narrow-band
        # spectrum of the drive's harmonics needs the whole window, not 1 ms segments
        self._load = np.zeros((1024, len(WALLS)))
        self._load_n = 0
        self.load_dt = self.plan.every * dem_time_step
        # the window's sum of every record column (amplitudes over the compression, which the
        # weights of a wall do not see): where on each wall its total force acts on average (the
        # narrow-band modal route, coupling.stages.sound_narrowband_power)
        self._column_sum = np.zeros(self.patches.columns)
        # softened contacts: wall impacts compressed, held contacts on the real clock
        # (coupling.stages.wall_events); the k-Wave windows pass False, as their sources are the
        # compressed rows this recorder returns
        self.separator = None
        self.wall_duration = 0.0
        if separate_held and self.plan.compression < 1.0:
            from coupling.stages.wall_events import WallImpactSeparator
            self.max_impact = held_contact_threshold(case)
            self.separator = WallImpactSeparator(
                self.patches.columns, self.plan.compression,
                max_samples=math.ceil(self.max_impact / (self.plan.every * dem_time_step)),
                segment_samples=ns, normal_columns=self.patches.count)

    def __call__(self, f):
        """Add one force sample; with ``block = 1`` returns its wall-patch normal forces (N,
        time-compressed; the record's first ``patches.count`` columns), else None."""
        c = self.plan.compression
        ids = f.ids
        if self.radius is None:
            self.radius = np.empty(ids.size)
            self.radius[ids] = f.radius
            self.accel = np.zeros((self.patch_force.shape[0], ids.size, 3), dtype=np.float32)
        row = None
        if self.block == 1:
            self.accel[self.k, ids] = f.force / (f.mass[:, None] * c)
            keys, patch, fn = self.wall_contacts(f)
            self._keep_load(self._wall_loads(keys, fn))
            self.patch_force[self.k] = np.bincount(patch, weights=fn / c, minlength=self.patches.columns)
            row = self.patch_force[self.k, :self.patches.count].copy()
            self._column_sum += self.patch_force[self.k]
            if self.separator is not None:
                self.separator.push(keys, patch, fn)
                self._wall_segments()
        else:
            rows = _ROWS.get(self)
            if rows is None:
                from dem.force_rows import RowWriter
                rows = _ROWS[self] = RowWriter(self.accel)
            rows(self.k, f.force, f.mass, ids, c)  # f.force / (f.mass * c), bit for bit
            # the rows touching a wall: few, the bed's boundary. Without the DEM's mask, the rows
            # with a normal component (bottom z, side x or y, lid z): the other rows' normal
            # forces are zero on every wall, and zeros are dropped below
            if f.walls_touched is not None:
                touching = np.flatnonzero(f.walls_touched)
            else:
                wf = f.wall_force.reshape(len(ids), 9)
                touching = np.flatnonzero((wf[:, 2] != 0) | (wf[:, 3] != 0) | (wf[:, 4] != 0) | (wf[:, 8] != 0))
            self._pending.append((f.container_z, ids[touching], f.x[touching], f.wall_force[touching]))
        self.k += 1
        if len(self._pending) == self.block or self.k == self.accel.shape[0]:
            self._wall_block()
        if self.k == self.accel.shape[0]:
            self._transform()
        return row

    def _wall_segments(self):
        for seg in self.separator.segments():
            self.add_wall_segment(seg, seg.shape[0] * self.plan.dt)

    def _wall_block(self):
        """The pending samples' wall contacts: patch forces into the segment, and to the separator."""
        if not self._pending:
            return
        c, n, nb = self.plan.compression, self.patches.columns, len(self._pending)
        z, ids, x, wf = zip(*self._pending)
        self._pending = []
        counts = np.array([len(i) for i in ids])
        ids, x, wf = np.concatenate(ids), np.concatenate(x), np.concatenate(wf)
        fn, patch = self.patches.wall_forces(x, np.repeat(np.asarray(z, dtype=float), counts), wf)
        on = fn != 0.0
        sample = np.broadcast_to(np.repeat(np.arange(nb), counts)[:, None, None], on.shape)[on]
        patch, fn, keys = self.patches.contact_columns(patch, fn, ids[:, None] * 3 + np.arange(3))
        # bincount adds in input order: each patch's sum is the one-sample-at-a-time sum
        rows = np.bincount(sample * n + patch, weights=fn / c, minlength=nb * n).reshape(nb, n)
        self.patch_force[self.k - nb:self.k] = rows
        # cumsum adds sample after sample, as block = 1 does: the same sums bit for bit
        self._column_sum = np.cumsum(np.vstack([self._column_sum, rows]), axis=0)[-1]
        self._keep_load(self._wall_loads(keys, fn, sample, nb))
        if self.separator is not None:
            self.separator.push_block(sample, keys, patch, fn, nb)
            self._wall_segments()

    def _wall_loads(self, keys, fn, sample=None, nb: int = 1):
        """Total normal force on bottom, side and lid (nb samples, 3) from wall_contacts' keys and
        values: the normal component's entries only (component 0 of each contact key)."""
        m = self.patches.components
        normal = keys % m == 0
        wall = (keys[normal] // m) % 3
        at = wall if sample is None else sample[normal] * 3 + wall
        return np.bincount(at, weights=fn[normal], minlength=nb * 3).reshape(nb, 3)

    def _keep_load(self, rows):
        """Append samples' total normal force per wall (samples, 3), N as the DEM felt them."""
        n = self._load_n + rows.shape[0]
        if n > self._load.shape[0]:
            grown = np.zeros((max(n, 2 * self._load.shape[0]), self._load.shape[1]))
            grown[:self._load_n] = self._load[:self._load_n]
            self._load = grown
        self._load[self._load_n:n] = rows
        self._load_n = n

    @property
    def wall_load(self) -> np.ndarray:
        """Total normal force of the balls on bottom, side and lid at each sample of the window
        (samples, 3), N, every ``load_dt`` s of DEM time."""
        return self._load[:self._load_n]

    @property
    def column_sum(self) -> np.ndarray:
        """Each record column summed over the window's samples (N): where on each wall its
        total force acts on average (coupling.stages.sound_narrowband_power)."""
        return self._column_sum

    def wall_contacts(self, f):
        """The sample's non-zero particle-wall record entries: keys ((particle id x 3 + wall:
        bottom, side, lid) x components + component: normal; with the modal model also the two in
        the face's plane and the two moments), record columns (WallPatches) and values (N and N m,
        as the DEM felt them)."""
        wf = f.wall_force
        touching = np.flatnonzero(wf.reshape(len(wf), -1).any(axis=1))  # few: the bed's boundary
        fn, patch = self.patches.wall_forces(f.x[touching], f.container_z, wf[touching])
        patch, fn, keys = self.patches.contact_columns(patch, fn, f.ids[touching][:, None] * 3 + np.arange(3))
        return keys, patch, fn

    def add_wall_segment(self, patch_force, covered: float):
        """Add one segment of patch forces (output samples, record columns: WallPatches) that
        covers ``covered`` seconds of the window (DEM time). The plate models see the normal
        columns, the modal model all of them."""
        dt = self.plan.dt
        normal = patch_force[:, :self.patches.count]
        # only the patches pressed in this segment are transformed (most are not, and a column of
        # zeros transforms to zeros); the sums below then add the same numbers in the same order
        f2 = np.zeros((self.freq.size, normal.shape[1]))
        pressed = np.flatnonzero(normal.any(axis=0))
        f2[:, pressed] = (np.abs(np.fft.rfft(normal[:, pressed], axis=0)) ** 2 * dt * dt)
        for wall in range(3):
            self.wall_f2[wall] += f2[:, self.patches.wall_of == wall].sum(axis=1)
        if self.modal is not None:
            self.modal.add_segment(patch_force)
        self.wall_duration += covered

    def flush(self):
        """End of the record: transform the samples held (zero-padded to a full segment)."""
        self._wall_block()
        self._transform()
        if self.separator is not None:
            segments, valid = self.separator.finish()
            for j, seg in enumerate(segments):
                self.add_wall_segment(seg, (valid if j == len(segments) - 1 else seg.shape[0]) * self.plan.dt)

    def _transform(self):
        """Transform the samples held (zero-padded to a full segment) and add their spectra."""
        if self.k == 0 or self.accel is None:
            return
        dt = self.plan.dt
        self.accel[self.k:] = 0.0
        self.patch_force[self.k:] = 0.0
        w = 2 * math.pi * self.freq
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_w2 = np.where(w > 0, 1.0 / w**2, 0.0)
        # orthogonal dipoles radiate independently: |A|^2 summed over the components
        a2 = (np.abs(scipy.fft.rfft(self.accel, axis=0, workers=-1)) ** 2).sum(axis=2) * (dt * dt)
        radii, group = np.unique(self.radius, return_inverse=True)
        for g, a in enumerate(radii):
            r_rad = sphere_radiation_resistance(w, a, self.medium)
            self.particles += 2.0 * r_rad * inv_w2 * a2[:, group == g].sum(axis=1)
        covered = self.k * self.plan.every * self.dem_dt  # the compressed record holds this much DEM time
        self.duration += covered
        if self.separator is None:
            self.add_wall_segment(self.patch_force, covered)
        self.segments += 1
        self.k = 0


    @property
    def spectrum(self) -> dict:
        """Energy densities (J/Hz) so far: particles, wall (sum of the walls), wall_by_wall (3, f).

        The plate models are linear in |F|², so they are applied once, here, to the running sum
        (the infinite plate's wavenumber integral costs ~0.1 s per call)."""
        by_wall = self.wall_spectra(self.wall_model)
        return {"particles": self.particles, "wall": by_wall.sum(axis=0), "wall_by_wall": by_wall}

    def wall_spectra(self, model: str, wall: Plate | None = None) -> np.ndarray:
        """dE/df (J/Hz) radiated outwards by bottom, side and lid, (3, frequencies).

        ``plate``: a finite plate of the wall's area (drive-point radiation below coincidence
        plus the reverberant bending field, acoustic.fastpath); ``infinite_plate``: the damped
        infinite plate (acoustic.plate), whose bending waves never come back; ``modal``: the
        cup's modes (coupling.stages.sound_modal), for a recorder built with that model.
        ``wall``: another wall plate (material, thickness, loss factor) on the same forces, for
        the plate models (bench/sound_paths.py).
        """
        plates, f1 = self.plates, self.mode_frequency
        if wall is not None:
            if model == "modal":
                raise ValueError("a wall plate variant needs acoustic.wall_model = plate or infinite_plate")
            plates = cup_plates(self.patches.R, self.patches.H, wall)
            f1 = wall_mode_frequencies(self.patches.R, wall)
        if model == "modal":
            from coupling.stages.sound_modal import modal_wall_spectra
            out = modal_wall_spectra(self.modal, self.plates, self.medium)
            cal = self.wall_calibration
            return out if cal is None else out * cal.factor(self.freq)
        out = np.zeros((3, self.freq.size))
        for wall in range(3):
            f2 = self.wall_f2[wall]
            if not f2.any():
                continue
            if model == "plate":
                out[wall] = plate_radiated_energy_spectrum(self.freq, np.sqrt(f2), plates[wall], self.medium)[0]
            else:
                out[wall] = infinite_plate_radiated_energy_spectrum(self.freq, np.sqrt(f2), plates[wall], self.medium)
            out[wall] *= stiffness_controlled(self.freq, f1[wall])
        return out


def _level(x, ref):
    with np.errstate(divide="ignore"):
        return 10 * np.log10(np.maximum(np.asarray(x, dtype=float), 0.0) / ref)


def acoustic_dataset(case, rec: SoundRecorder, window: float, attrs: dict, field=None):
    """acoustic.nc: spectra, band energies and powers per path, L_W, microphone levels, and the
    sound generated into the air with where it goes (coupling.stages.sound_ledger).

    ``window``: the analysis window the recorder covered (s). ``field``: optional dict of
    per-band field/analytic ratios per path from the k-Wave windows (coupling.stages.sound_field).
    """
    import xarray as xr
    from acoustic.power import P_REF_W

    edges = list(case.acoustic.band_edges)
    labels = band_labels(edges)
    freq = rec.freq
    from coupling.stages.sound_ledger import ledger_variables, sound_ledger

    ledger = sound_ledger(case, rec, window)
    interior = ledger.interior[0]
    spectrum = ledger.radiated
    energy = band_energies(freq, spectrum, edges)  # (path, band)
    method = np.full((len(PATHS), len(labels)), "analytic", dtype=object)
    extra, mic_coords = {}, {}
    if field is not None:
        # microphone levels from the field: each path's Kirchhoff-Helmholtz exposure per joule the
        # field radiated, times the joules the analysis window radiates to the room (the particles
        # path's transmitted field is taken to keep the interior field's directivity); the
        # finite-plate wall path has no field: free-field spreading of its power instead
        fe = np.where(field["field_energy"] > 0, field["field_energy"], np.inf)
        p2 = field["exposure"][0] / fe[0] * energy[0] / window
        if field["wall_field"]:
            p2 = p2 + field["exposure"][1] / fe[1] * energy[1] / window
        else:
            # the wall's power spread evenly over the measurement surface's solid angle (2π over
            # the table, 4π free), from its centre; the near-field microphone as in free field
            hemi = field.get("surface", "sphere") == "hemisphere"
            c = case.container
            middle = np.array([0.0, 0.0, 0.5 * c.inner_height])
            origin = np.array([0.0, 0.0, -c.wall_thickness]) if hemi else middle
            r = np.linalg.norm(field["microphones"] - origin, axis=1)
            r[-1] = np.linalg.norm(field["microphones"][-1] - middle)
            spread = np.full(r.shape, 4 * math.pi)
            spread[:-1] = 2 * math.pi if hemi else 4 * math.pi
            p2 = p2 + (rec.medium.rho * rec.medium.c * (energy[1] / window))[None, :] / (spread[:, None] * r[:, None] ** 2)
        lp = _level(p2, 20e-6**2)
        where = ("the 10 ISO 3744 key positions on a 1 m hemisphere over the rigid table plane through the cup's "
                 "outer bottom face (each pressure with its image's)" if field.get("surface") == "hemisphere" else
                 "the 20 ISO 3744 positions on a 1 m sphere about the container (free field)")
        extra["level_iso3744"] = (("microphone", "band"), lp[:-1], {
            "units": "dB", "reference": P_REF_PRESSURE, "long_name": f"sound pressure level at {where}, "
            "Kirchhoff-Helmholtz extrapolation of the k-Wave windows", "surface": field.get("surface", "sphere")})
        extra["level_near_field_mic"] = (("band",), lp[-1], {
            "units": "dB", "reference": P_REF_PRESSURE, "long_name": "sound pressure level 10 mm off the side wall at mid height "
            "(the paper's near-field microphone), Kirchhoff-Helmholtz extrapolation; over the hemisphere with the "
            "table's image"})
        mic_coords = {"microphone": np.arange(lp.shape[0] - 1),
                      "microphone_position": (("microphone", "component"), field["microphones"][:-1],
                                              {"units": "m", "long_name": "ISO 3744 position, container frame"}),
                      "component": ["x", "y", "z"]}
        energy = energy * field["ratio"]          # (path, band), 1 where the grid cannot resolve
        method = field["band_method"]
        extra["field_ratio"] = (("path", "band"), field["ratio"], {
            "units": "1", "long_name": "k-Wave window energy / analytic energy of the same window",
            "windows": field["windows"], "window": field["window"], "grid_cells_per_axis": field["grid_n"],
            "f_top": field["f_top"]})
    power = energy / window
    total_power = power.sum(axis=0)
    c = case.container
    # conformal surface 10 mm outside the container: L_p = L_W - 10 lg(S / 1 m^2) (ISO 3744 relation)
    ro, ho = c.inner_radius + c.wall_thickness + 0.01, c.inner_height + 2 * c.wall_thickness + 0.02
    s_near = 2 * math.pi * ro * ho + 2 * math.pi * ro**2
    lw = _level(power.sum(axis=0), P_REF_W)
    var = lambda dims, data, units, name, **kw: (dims, data, {"units": units, "long_name": name, **kw})
    ds = xr.Dataset(
        {
            "spectrum": var(("path", "frequency"), spectrum / window, "J Hz-1 s-1",
                            "radiated energy spectral density per second outside the container"),
            "spectrum_interior": var(("frequency",), interior / window, "J Hz-1 s-1",
                                     "energy the balls radiate into the interior air, per second"),
            "spectrum_generated": var(("path", "frequency"), ledger.generated / window, "J Hz-1 s-1",
                                      "energy spectral density generated into the air per second (before the "
                                      "wall: interior air, and the walls' outer faces)"),
            "band_energy": var(("band", "path"), energy.T, "J", "radiated energy over the analysis window"),
            "band_power": var(("band", "path"), power.T, "W", "mean radiated power"),
            "sound_power_level": var(("path",), _level(power.sum(axis=1), P_REF_W), "dB",
                                     "L_W = 10 lg(W / 1 pW), paper eq. 25", reference=P_REF_POWER),
            "sound_power_level_band": var(("band",), lw, "dB", "L_W per band, both paths", reference=P_REF_POWER),
            "level_1m": var(("band",), lw - 10 * np.log10(4 * math.pi), "dB",
                            "mean sound pressure level on the 1 m sphere of ISO 3744, free field "
                            "(L_p = L_W - 10 lg(4 pi r^2 / 1 m^2); the analytic path has no directivity)",
                            reference=P_REF_PRESSURE),
            "level_near_10mm": var(("band",), lw - 10 * np.log10(s_near), "dB",
                                   "level on a surface 10 mm outside the container (the paper's near-field "
                                   "microphone): L_W - 10 lg(S / 1 m^2)", reference=P_REF_PRESSURE),
            "band_method": (("path", "band"), np.asarray(method, dtype=object),
                            {"long_name": "analytic sum, or analytic sum calibrated by k-Wave windows"}),
            "band_edges": (("band_edge",), np.array(edges, dtype=float),
                           {"units": "Hz", "long_name": "edges between the frequency bands"}),
        } | extra,
        coords={"frequency": ("frequency", freq, {"units": "Hz"}), "band": labels, "path": PATHS, **mic_coords},
        attrs={**attrs, "particles_to_outside": ledger.description,
               "sample_interval": rec.plan.dt, "dem_steps_per_sample": rec.plan.every,
               "time_compression": rec.plan.compression, "f_nyquist": rec.plan.f_nyquist,
               "segments": rec.segments, "window": window,
               "wall_held_contacts": ("none: contacts are not softened" if rec.separator is None else
                                      f"particle-wall contacts longer than {rec.max_impact:.3g} s of DEM time are held "
                                      "(weight, drive-rate load) and kept on the real clock, shorter ones are impacts "
                                      f"compressed to the Hertz duration: {rec.separator.impacts} impacts, "
                                      f"{rec.separator.held_contacts} held contacts"),
               "method": "field" if field is not None else "analytic"},
    )
    if rec.modal is not None:
        from coupling.stages.sound_modal import modal_variables
        variables, coords = modal_variables(rec.modal, rec.wall_duration)
        ds = ds.assign_coords(coords).assign(variables)
    if rec.wall_calibration is not None:
        from coupling.stages.sound_wall_field import calibration_variables
        variables, coords = calibration_variables(rec.wall_calibration)
        ds = ds.assign_coords(coords).assign(variables)
    variables, coords = ledger_variables(ledger, edges, window, None if field is None else field["ratio"])
    ds = ds.assign_coords(coords).assign(variables)
    from coupling.stages.sound_narrowband import narrowband_variables
    variables, coords = narrowband_variables(rec.wall_load, rec.load_dt, case.drive.frequency)
    ds = ds.assign_coords(coords).assign(variables)
    from coupling.stages.sound_narrowband_power import narrowband_power_variables
    ds = ds.assign(narrowband_power_variables(case, rec, None if field is None else field["ratio"]))
    ds = move_numbers(ds, scalars.ACOUSTIC)
    return ds.assign(acoustician_variables(spectrum / window, freq, edges,
                                           None if field is None else field["ratio"]))


def acoustician_variables(psd, freq, edges, ratio=None) -> dict:
    """One-third-octave sound power levels and A-weighted L_WA by path (acoustic.levels).

    ``psd`` (path, frequency) in W/Hz; ``ratio`` (path, band): the k-Wave calibration of the
    case's bands, applied to every bin of its band so that third octaves sum to band_power."""
    import xarray as xr
    from acoustic.levels import a_weighting_db, band_powers, level_db, third_octave_bands, weighted_power
    from acoustic.power import P_REF_W

    psd = np.asarray(psd, dtype=float)
    if ratio is not None:
        band_of = np.searchsorted(np.asarray(edges, dtype=float), freq, side="right")
        psd = psd * np.asarray(ratio)[:, band_of]
    top = float(freq[-1]) if len(freq) else 0.0
    bands = third_octave_bands(20.0, max(top, 20.0))
    power, resolved = band_powers(freq, psd, bands["lower"], bands["upper"])
    a_weight = a_weighting_db(bands["centre"])
    lwa = level_db(weighted_power(freq, psd), P_REF_W)
    lwa_total = level_db(weighted_power(freq, psd.sum(axis=0)), P_REF_W)
    dims = ("path", "third_octave")
    note = ("NaN where the band is narrower than the spectrum's bin spacing "
            f"({float(np.max(np.diff(freq))) if len(freq) > 1 else float('nan'):.4g} Hz): not resolved")
    return {
        "third_octave_power": (dims, power, {"units": "W", "long_name": "radiated sound power per one-third-octave "
                                             "band (IEC 61260-1 base-10 bands)", "comment": note}),
        "third_octave_level": (dims, level_db(power, P_REF_W), {
            "units": "dB", "reference": P_REF_POWER, "long_name": "sound power level per "
            "one-third-octave band, 10 lg(W_band / 1 pW)", "comment": note}),
        "third_octave_level_a": (dims, level_db(power, P_REF_W) + a_weight, {
            "units": "dB", "reference": P_REF_POWER, "long_name": "A-weighted sound power level per "
            "one-third-octave band (IEC 61672-1 weight at the exact mid-band frequency)", "comment": note}),
        "third_octave_resolved": (("third_octave",), resolved.astype(np.int8), {
            "long_name": "whether the spectrum resolves the band", "flag_values": np.array([0, 1], np.int8),
            "flag_meanings": "not_resolved resolved"}),
        "a_weighting": (("third_octave",), a_weight, {"units": "dB", "reference": "1",
                                                      "comment": "a gain: 10 lg(weighted / unweighted power)",
                                                      "long_name": "A-weighting at the band's "
                                                      "exact mid-band frequency (IEC 61672-1)"}),
        "sound_power_level_a": (("path",), lwa, {
            "units": "dB", "reference": P_REF_POWER, "long_name": "A-weighted sound power level L_WA, "
            "10 lg(integral of S(f) 10^(A(f)/10) df over 20 Hz-20 kHz / 1 pW), on the spectrum's own grid"}),
        "sound_power_level_a_total": ((), float(lwa_total), {
            "units": "dB", "reference": P_REF_POWER, "long_name": "A-weighted sound power level L_WA "
            "of both paths together"}),
    } | {"third_octave": ("third_octave", bands["nominal"], {
            "units": "Hz", "long_name": "nominal mid-band frequency of the one-third-octave band",
            "bounds": "third_octave_bounds"}),
         "third_octave_bounds": (("third_octave", "bounds"), np.stack([bands["lower"], bands["upper"]], axis=1),
                                 {"units": "Hz", "long_name": "band edges (exact, IEC 61260-1 base 10)"})}
