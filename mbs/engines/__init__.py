"""Engines: independent ways to solve the same coupled model (mbs.physics.scenario.CoupledModel):
``exudyn`` (the multibody engine), ``newmark`` (the in-house cross-check) and ``spectral`` (the
linearised model's ensemble RMS). They import mbs.util, excitation, physics and analysis (to
build their Results), never mbs.simulation, the command line or the env."""
