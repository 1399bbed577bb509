"""Output files: the atomic writer, run folders, checkpoints, VTU and the run's figures."""
