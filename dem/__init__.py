"""Warp-kernel DEM; ``Sample`` and ``ForceSample`` are what a run hands its readers."""

from .samples import ForceSample, Sample

__all__ = ["ForceSample", "Sample"]
