"""The stages of a run: the DEM, the heat stage, the sound stage and its k-Wave windows."""
