"""Softened contacts on the wall path: impacts back on the Hertz clock, held contacts on the real one.

Softened contacts (dem.stiffness_scale s < 1) last s^(-2/5) times too long, and the sound stage
compresses its records in time by c = s^(2/5), with the amplitude divided by c, so that each
impact gets back its Hertz duration and keeps its impulse. That is right for impacts and wrong
for the forces of balls that rest on, or are pressed against, the wall: the bed's weight and its
drive-rate reaction. Those are no softening artefact, and compressing them moves the drive
harmonics up by 1/c (100 Hz to 630 Hz at the fast preset) and raises their amplitude by 1/c,
right into the band where the cup's walls start to radiate. On the paper's states c, d and e
that put the fast preset's sound power level 7 dB above standard fidelity's; sorted as below,
the wall path's audible power comes within 2 dB (docs/held_contacts.md).

:class:`WallImpactSeparator` therefore sorts the particle-wall contacts by duration. A contact
that ends within ``max_samples`` DEM samples (a few Hertz contact times of a slow impact at the
softened stiffness) is an impact: its force history goes onto the output clock compressed, as
before. A contact that lasts longer is held: its load stays on the real clock (DEM time is real time;
only the contact law was softened), linearly interpolated onto the output samples, while the
landing that starts it, the part of its first force peak above a straight loading ramp
(:func:`split_landing`), is an impact like the others and is compressed.

Output rows are per wall patch, sampled at ``c × (DEM sample interval)``, the same clock as the
particles path, so both paths share the frequency grid. The columns may carry more than normal
forces (the sound stage's in-plane components, after its ``normal_columns`` normal ones): each
component is a contact of its own key, sorted by its own duration, but only a normal force's
landing is split off a held contact (a friction force has no loading ramp to split it from: a held
contact's in-plane force stays whole on the real clock), and only normal contacts are counted.
"""

from __future__ import annotations

import math

import numpy as np


def split_landing(forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A held contact's first samples as (landing, load), landing + load = forces on the head.

    The head runs from the contact's start through its first force peak down to the next local
    minimum, where the landing has rung out. The load over the head is the straight ramp from
    zero to the force there, and the landing is what lies above it: a pulse that starts and ends
    at zero, so neither clock gets a step. ``load`` covers the whole history (ramp, then the
    forces as they are); ``landing`` only the head.
    """
    j = int(np.argmax(forces))
    while j + 1 < len(forces) and forces[j + 1] <= forces[j]:
        j += 1
    ramp = forces[j] * np.arange(j + 1) / max(j, 1)
    load = forces.copy()
    load[:j + 1] = ramp
    return forces[:j + 1] - ramp, load


class WallImpactSeparator:
    """Streams per-sample particle-wall normal forces, yields finished output segments.

    ``push(keys, patches, forces)`` once per DEM sample with the non-zero normal forces
    (N) of that sample, or ``push_block`` once per block of samples (the same outputs, bit for
    bit, at a fraction of the cost: the sound stage's path); ``segments()`` returns the output segments (ns, n_patches) that no
    undecided contact can still change; ``finish()`` decides every open contact by its age so
    far and returns the rest, the last segment zero-padded.
    """

    def __init__(self, n_patches: int, compression: float, max_samples: int, segment_samples: int,
                 split_landings: bool = True, normal_columns: int | None = None):
        if not 0.0 < compression < 1.0:
            raise ValueError(f"compression {compression} must lie in (0, 1): at 1 nothing is softened")
        self.n = n_patches
        self.c = compression
        self.max_samples = max(1, int(max_samples))
        self.ns = segment_samples
        self.split_landings = split_landings  # False: a held contact's landing stays softened too
        self.normal_columns = n_patches if normal_columns is None else int(normal_columns)
        self.k = 0                               # DEM samples pushed so far
        self.open: dict[int, list] = {}          # contact key -> [start sample, patches, forces]
        self.held: set[int] = set()              # keys of contacts known to be held
        # the buffers hold only the columns a contact has touched: column j of the record is
        # buffer column slot[j] (-1: never touched), and buffer column i is record column used[i]
        self.slot = np.full(n_patches, -1, dtype=np.int64)
        self.used = np.zeros(0, dtype=np.int64)
        self.slow = np.zeros((0, 0))             # held forces per DEM sample, from slow_base on
        self.slow_base = 0
        self.fast = np.zeros((0, 0))             # compressed impacts per output sample, from out_base on
        self.out_base = 0                        # first output sample not yet returned
        self.impacts = 0
        self.held_contacts = 0

    # -- input ----------------------------------------------------------------------------

    def _grow(self, name: str, rows: int):
        buf = getattr(self, name)
        if buf.shape[0] < rows:
            extra = max(rows - buf.shape[0], buf.shape[0], 64)
            setattr(self, name, np.vstack([buf, np.zeros((extra, buf.shape[1]))]))

    def _columns(self, patches) -> np.ndarray:
        """Buffer columns of record columns ``patches``, making room for ones not touched before."""
        patches = np.asarray(patches, dtype=np.int64)
        new = np.unique(patches[self.slot[patches] < 0])
        if new.size:
            self.slot[new] = self.used.size + np.arange(new.size)
            self.used = np.concatenate([self.used, new])
            for name in ("slow", "fast"):
                buf = getattr(self, name)
                if buf.shape[1] < self.used.size:
                    wide = np.zeros((buf.shape[0], max(2 * buf.shape[1], self.used.size, 16)))
                    wide[:, :buf.shape[1]] = buf
                    setattr(self, name, wide)
        return self.slot[patches]

    def _deposit_slow(self, rows, patches, forces):
        rows = np.asarray(rows) - self.slow_base
        cols = self._columns(patches)
        self._grow("slow", int(rows.max()) + 1)
        np.add.at(self.slow, (rows, cols), np.asarray(forces))

    def _deposit_impact(self, start: int, patches, forces, count: bool = True):
        # output samples before out_base are returned already; segments() only returns what no
        # open contact can reach, so a pulse never starts before out_base
        rows = int(round(start / self.c)) - self.out_base + np.arange(len(forces))
        cols = self._columns(patches)
        self._grow("fast", int(rows.max()) + 1)
        np.add.at(self.fast, (rows, cols), np.asarray(forces) / self.c)
        self.impacts += int(count and patches[0] < self.normal_columns)

    def _close(self, entry: list, impact: bool):
        start, patches, forces = entry
        if impact and start > 0:
            self._deposit_impact(start, patches, forces)
            return
        normal = patches[0] < self.normal_columns
        self.held_contacts += int(normal)
        rows = start + np.arange(len(forces))
        # open when the record began: no landing in the record
        if start == 0 or not self.split_landings or not normal:
            self._deposit_slow(rows, patches, forces)
            return
        landing, load = split_landing(np.asarray(forces, dtype=float))
        if landing.any():
            self._deposit_impact(start, patches[:len(landing)], landing, count=False)  # the held contact's
        self._deposit_slow(rows, patches, load)

    def push(self, keys, patches, forces):
        """One DEM sample: contact keys (unique ints, e.g. particle id × 3 + wall), patch, force."""
        k = self.k
        now = set()
        held_p, held_f = [], []
        for key, p, f in zip(np.asarray(keys).tolist(), np.asarray(patches).tolist(), np.asarray(forces).tolist()):
            now.add(key)
            if key in self.held:
                held_p.append(p)
                held_f.append(f)
                continue
            entry = self.open.get(key)
            if entry is None:
                self.open[key] = [k, [p], [f]]
            else:
                entry[1].append(p)
                entry[2].append(f)
                if k - entry[0] >= self.max_samples:  # too long for an impact: held from its start
                    del self.open[key]
                    self.held.add(key)
                    self._close(entry, impact=False)
        if held_p:
            self._deposit_slow(np.full(len(held_p), k), held_p, held_f)
        for key in [key for key in self.open if key not in now]:
            self._close(self.open.pop(key), impact=True)
        self.held &= now
        self.k += 1

    def push_block(self, samples, keys, patches, forces, count: int):
        """``count`` DEM samples at once, with the same outputs, bit for bit, as ``count`` calls of
        ``push``: ``samples`` (0 .. count-1) is each record's sample within the block, and the
        records come in sample order, each sample's in the order ``push`` would get them.

        Bit for bit because every deposit lands in the same buffer cell in the same order: a
        contact's records are grouped into runs of consecutive samples (one run, one contact),
        each run's fate (impact, held, still open) follows from its start and length, and all
        deposits of the block go into one ``np.add.at`` per buffer, sorted as ``push`` makes them
        (by the sample that decides them; within it, contacts turning held in the sample's order,
        then the held contacts' loads, then the contacts that ended, oldest first)."""
        if count <= 0:
            return
        k0, last = self.k, self.k + count - 1
        if len(keys) == 0 and not self.open:
            self.held = set()
            self.k += count
            return
        # open contacts carried in: their records, samples start .. k0-1, oldest contact first
        carried = list(self.open.values())
        nc = len(carried)
        lens = np.array([len(e[2]) for e in carried], dtype=np.int64)
        c_start = np.array([e[0] for e in carried], dtype=np.int64)
        c_keys = np.array(list(self.open.keys()), dtype=np.int64)
        S = np.concatenate([np.concatenate([np.arange(a, a + n) for a, n in zip(c_start, lens)]) if nc else
                            np.zeros(0, np.int64), k0 + np.asarray(samples, dtype=np.int64)])
        K = np.concatenate([np.repeat(c_keys, lens), np.asarray(keys, dtype=np.int64)])
        P = np.concatenate([np.concatenate([np.asarray(e[1], dtype=np.int64) for e in carried]) if nc else
                            np.zeros(0, np.int64), np.asarray(patches, dtype=np.int64)])
        F = np.concatenate([np.concatenate([np.asarray(e[2], dtype=float) for e in carried]) if nc else
                            np.zeros(0), np.asarray(forces, dtype=float)])
        # R: order within a sample (the block's record index; carried records come before)
        nr = len(K) - int(lens.sum())
        R = np.concatenate([np.full(int(lens.sum()), -1, np.int64), np.arange(nr)])
        # rank of each carried contact, by its first record; new contacts after all of them
        rank = np.concatenate([np.repeat(np.arange(nc), lens), nc + np.arange(nr)])
        o = np.lexsort((S, K))
        S, K, P, F, R, rank = S[o], K[o], P[o], F[o], R[o], rank[o]
        m = len(K)
        new_run = np.ones(m, bool)
        new_run[1:] = (K[1:] != K[:-1]) | (S[1:] != S[:-1] + 1)
        first = np.flatnonzero(new_run)
        end_idx = np.append(first[1:], m) - 1
        start, end, run_key = S[first], S[end_idx], K[first]
        run_of = np.cumsum(new_run) - 1
        held_in = np.isin(run_key, np.fromiter(self.held, np.int64, len(self.held))) & (start == k0)
        trig = start + self.max_samples
        becomes = ~held_in & (end >= trig)
        closes = ~held_in & ~becomes & (end < last)
        stays = ~held_in & ~becomes & (end == last)
        # deposits: (buffer row, patch, value, event sample, phase, order) per record
        slow, fast = [], []
        held_rec = held_in[run_of] | (becomes[run_of] & (S > trig[run_of]))
        if held_rec.any():  # loads of held contacts: phase 1 of their own sample
            slow.append((S[held_rec], P[held_rec], F[held_rec], S[held_rec], np.ones(int(held_rec.sum()), np.int64),
                         R[held_rec]))
        for j in np.flatnonzero(becomes):  # turning held at start + max_samples: phase 0
            a, b = first[j], first[j] + self.max_samples + 1
            e, order = int(trig[j]), int(R[b - 1])
            self._held_deposits(slow, fast, int(start[j]), P[a:b], F[a:b], e, 0, order)
        for j in np.flatnonzero(closes & (start == 0)):  # open when the record began: held
            a, b = first[j], end_idx[j] + 1
            self._held_deposits(slow, fast, 0, P[a:b], F[a:b], int(end[j]) + 1, 2, int(rank[a]))
        imp = np.flatnonzero(closes & (start > 0))
        if imp.size:  # impacts, compressed: phase 2 of the sample after their last, oldest first
            rec = closes[run_of] & (start[run_of] > 0)
            r0 = np.rint(start[run_of[rec]] / self.c).astype(np.int64)
            fast.append((r0 + S[rec] - start[run_of[rec]], P[rec], F[rec] / self.c, end[run_of[rec]] + 1,
                         np.full(int(rec.sum()), 2, np.int64), rank[first[run_of[rec]]]))
            self.impacts += int((P[first[imp]] < self.normal_columns).sum())
        self._add(slow, "slow", self.slow_base)
        self._add(fast, "fast", self.out_base)
        # what is carried out: contacts still open at the block's last sample, oldest first
        self.open = {}
        for j in sorted(np.flatnonzero(stays), key=lambda j: rank[first[j]]):
            a, b = first[j], end_idx[j] + 1
            self.open[int(run_key[j])] = [int(start[j]), P[a:b].tolist(), F[a:b].tolist()]
        self.held = set(run_key[(held_in | becomes) & (end == last)].tolist())
        self.k += count

    def _held_deposits(self, slow, fast, start, patches, forces, event, phase, order):
        """A contact decided held (``_close(impact=False)``), its deposits collected, not made."""
        normal = patches[0] < self.normal_columns
        self.held_contacts += int(normal)
        n = len(forces)
        rows = start + np.arange(n)
        tag = lambda n, sub: (np.full(n, event), np.full(n, phase), np.full(n, order))
        if start == 0 or not self.split_landings or not normal:
            slow.append((rows, patches, forces, *tag(n, 0)))
            return
        landing, load = split_landing(np.asarray(forces, dtype=float))
        if landing.any():
            nl = len(landing)
            fast.append((int(round(start / self.c)) + np.arange(nl), patches[:nl], landing / self.c, *tag(nl, 0)))
        slow.append((rows, patches, load, *tag(n, 0)))

    def _add(self, parts, name, base):
        """Make the collected deposits into buffer ``name`` (rows absolute, ``base`` its first), in
        the order ``push`` makes them: by event sample, phase, order, then within the deposit."""
        if not parts:
            return
        rows, patches, values, event, phase, order = (np.concatenate(x) for x in zip(*parts))
        within = np.concatenate([np.arange(len(p[0])) for p in parts])
        o = np.lexsort((within, order, phase, event))
        rows = rows[o] - base
        cols = self._columns(patches[o])
        self._grow(name, int(rows.max()) + 1)
        np.add.at(getattr(self, name), (rows, cols), values[o])

    # -- output ---------------------------------------------------------------------------

    def _decided_until(self) -> int:
        """Output samples before this index can no longer change: an open contact still deposits
        from its start on (compressed at start / c, or held at DEM sample start), and an output
        sample interpolates the held forces of the two DEM samples around it."""
        oldest = min((e[0] for e in self.open.values()), default=self.k)
        return max(0, int(math.floor((min(oldest, self.k) - 2) / self.c)))

    def _segment(self) -> np.ndarray:
        o = self.out_base + np.arange(self.ns)
        t = o * self.c - self.slow_base              # output times in DEM samples, slow-buffer frame
        i = np.floor(t).astype(int)
        w = (t - i)[:, None]
        self._grow("slow", int(i.max()) + 2)
        # interpolated on the patches that hold a load in the rows read (the others give zeros)
        i0 = int(i.min())
        rows = self.slow[i0:int(i.max()) + 2]
        cols = np.flatnonzero(rows.any(axis=0))
        rows = rows[:, cols]
        seg = np.zeros((self.ns, self.n))
        seg[:, self.used[cols]] = (1 - w) * rows[i - i0] + w * rows[i + 1 - i0]
        self._grow("fast", self.ns)
        seg[:, self.used] += self.fast[:self.ns, :self.used.size]
        # drop what is returned
        self.fast = self.fast[self.ns:]
        self.out_base += self.ns
        drop = int(math.floor(self.out_base * self.c)) - self.slow_base
        if drop > 0:
            self.slow = self.slow[drop:]
            self.slow_base += drop
        return seg

    def segments(self) -> list[np.ndarray]:
        out = []
        while self._decided_until() >= self.out_base + self.ns:
            out.append(self._segment())
        return out

    def finish(self) -> tuple[list[np.ndarray], int]:
        """Close every open contact; the remaining segments and the valid samples of the last."""
        for key in list(self.open):
            self._close(self.open.pop(key), impact=True)  # open ones are younger than max_samples
        end = int(math.floor((self.k - 1) / self.c)) + 1 if self.k else self.out_base  # output samples covered
        out, valid = [], self.ns
        while self.out_base < end:
            valid = min(self.ns, end - self.out_base)
            seg = self._segment()
            seg[valid:] = 0.0
            out.append(seg)
        return out, valid
