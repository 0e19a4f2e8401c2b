"""The model: parameters and presets, the vehicle (bodies, motors, car body beam), the track
(modal rail, sleepers, ballast, slab) and its block basis, the Hertz contact law, and the
scenario with the coupled model every engine solves. Imports mbs.util and mbs.excitation."""
