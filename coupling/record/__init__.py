"""Recorders that the DEM stage feeds sample by sample.

Every recorder has one shape (``Recorder``): it is called with each ``dem.Sample`` of the
analysis window and ends with ``dataset()``, an xarray Dataset whose variables carry
``units`` and ``long_name``; run-level attributes are merged by the caller
(``ds.assign_attrs(...)``). A recorder holds only plain values and arrays, so a checkpoint
can store it (coupling.output.checkpoint).

  series.SeriesRecorder     dem.nc: container motion, energies, the ledger, contacts
  profiles.ProfileRecorder  kinetic-energy profiles against height, granular temperature
  window.WindowRecorder     snapshots and heat rates for the heat stage
  frames.FrameRecorder      frames.nc: one drive period as the camera sees it
"""

from __future__ import annotations

from typing import Protocol

import xarray as xr

from dem import Sample


class Recorder(Protocol):
    def __call__(self, sample: Sample) -> None: ...

    def dataset(self) -> xr.Dataset: ...
