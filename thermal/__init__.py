"""graindamp.thermal: heat in a vibrated particle damper (docs/physics.md §5).

Plain inputs only (NumPy arrays, small dataclasses); never imports dem, acoustic or
coupling. Modules, in the order a coupling uses them:

* :mod:`thermal.air`          room air properties, mean free path, temperature jump
* :mod:`thermal.conductance`  contact conductances: solid spot, gas gap, wall, air
* :mod:`thermal.network`      particle capacities and links, effusivity split, mixing links
* :mod:`thermal.convection`   natural-convection coefficients of the outer faces
* :mod:`thermal.container`    axisymmetric scikit-fem model of the PMMA cup
* :mod:`thermal.solver`       monolithic implicit solver (BE / BDF2) with an energy budget
* :mod:`thermal.instruments`  virtual IR maps, probes, a recorder to an xarray Dataset

Submodules are imported on demand (``from thermal.solver import ThermalSolver``), so
importing :mod:`thermal` costs nothing when the heat physics is off.
"""
