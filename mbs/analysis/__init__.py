"""What is made of a run: the Result and its summary table, ride comfort, running safety, motor
health and fatigue indices, eigenmodes, comparison with measurements, and the animation.
Imports mbs.util, mbs.excitation and mbs.physics, never an engine (engines build Results)."""
