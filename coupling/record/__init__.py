"""Recorders that the DEM stage feeds sample by sample, each ending in ``dataset()``."""
