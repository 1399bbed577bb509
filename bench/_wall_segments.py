"""The wall segments a SoundRecorder hands its wall model, kept, so that a bench script can put
the same recorded forces through other wall models (bench/cup_modes.py, bench/modal_build_cost.py,
bench/wall_path_sensitivity.py). Only the columns a segment touches are stored; record_segments
runs a case's DEM with them kept."""

from __future__ import annotations

import numpy as np


class KeptSegments:
    """Wraps ``rec.add_wall_segment``: every segment still reaches the recorder's own model."""

    def __init__(self, rec):
        self.samples, self.columns = rec.plan.segment_samples, rec.patches.columns
        self.segments: list[tuple[np.ndarray, np.ndarray]] = []  # (columns touched, their block)
        self.durations: list[float] = []  # s of DEM time each segment holds
        add = rec.add_wall_segment

        def keep(seg, dur):
            on = np.flatnonzero(seg.any(axis=0))
            self.segments.append((on, seg[:, on].copy()))
            self.durations.append(dur)
            add(seg, dur)
        rec.add_wall_segment = keep

    def __len__(self) -> int:
        return len(self.segments)

    def dense(self, on, block) -> np.ndarray:
        """A kept segment as the recorder made it, (samples, columns)."""
        seg = np.zeros((self.samples, self.columns))
        seg[:, on] = block
        return seg


def record_segments(case, clock):
    """Run ``case``'s DEM with a SoundRecorder whose wall segments are kept: (the recorder,
    the KeptSegments, the DEM's seconds by ``clock``, e.g. time.process_time)."""
    from coupling.stages.dem import run_dem, step_plan
    from coupling.stages.sound import SoundRecorder

    rec = SoundRecorder(case, step_plan(case).time_step)
    kept = KeptSegments(rec)
    t0 = clock()
    rec = run_dem(case, on_forces=rec, force_every=rec.plan.every).on_forces
    rec.flush()
    return rec, kept, clock() - t0
