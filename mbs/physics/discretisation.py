"""Warnings (not refusals) for discretisation settings that are allowed but too coarse.

The thresholds come from the convergence study (``docs/convergence/``, ``studies/convergence.py``)
and ``docs/reliability.md``: below them the outputs named in the warning move by more than a few
per cent from their converged values, while the others (the motor outputs above all) hardly move.
"""
from __future__ import annotations

from .scenario import DEFAULT_MODES_PER_SLEEPER, DEFAULT_SLEEPERS, Scenario
from .slab import DEFAULT_SLAB_BAYS, DEFAULT_SLAB_MODES_PER_BAY

# measured at 250 km/h, German low, 10 s (docs/reliability.md): the wheel force std of Newmark
# is 17.2 kN with 37 sleepers, 6.09 kN with 40, 5.82 kN with 44, 5.79 kN with 52 and more;
# 0.5 rail modes per sleeper moves it and the motor pitch by ~2 %, 1 per sleeper by 0.5 %;
# dt = 8, 4, 2, 1 ms give 10.2, 6.29, 5.88, 5.80 kN against 5.785 kN at 0.5 ms
CONVERGED_SLEEPERS = 44           # window sleepers: the wheel force within 1 %
CONVERGED_MODES_PER_SLEEPER = 1   # rail modes per sleeper bay: within 1 %
CONVERGED_DT = 1e-3               # s, time-domain step: the wheel force and motor pitch within 1 %
FLAT_STEPS = 10                   # time steps across a wheel flat (docs/excitations.md)

# slab track, modes: measured at 250 and 350 km/h, German low, 10 s (0.5 s discarded), Newmark,
# against 100 bays with 4 rail and 3 slab modes per bay (docs/reliability.md): 1 rail mode per
# bay gives -0.6 to -1.2 % on the wheel force std, 1.5 per bay at most -0.6 %, 10 modes -22 to
# -33 %; 1/3 slab mode per bay -0.4 to -0.8 %, 1/2 per bay at most -0.15 %, 1 slab mode -4 to +33 %.
# Window length: the receptance at the wheels against a window of 600-900 bays, 0-500 Hz, at
# rest and moving at 250 and 350 km/h (studies/slab_window_receptance.py, docs/reliability.md):
# its ends reflect the track's waves (the rail's above ~200 Hz; on the elastic base the base
# beam's above its cut-on at ~29 Hz), within 1 % from these windows on
CONVERGED_SLAB_BAYS = {"rigid": 90, "elastic": 150}
CONVERGED_SLAB_RAIL_MODES_PER_BAY = 1.5
CONVERGED_SLAB_MODES_PER_BAY = 0.5


def discretisation_warnings(sc: Scenario, engine: str) -> list[str]:
    """The settings of ``sc`` outside the converged range for the outputs they affect, each
    with the outputs concerned and what to use instead."""
    from .rail_validity import rail_warnings
    out = rail_warnings(sc)         # the Euler-Bernoulli rail above its band (docs/rail.md)
    if sc.track == "ballasted":
        if sc.n_sleepers < CONVERGED_SLEEPERS:
            out.append(f"n_sleepers = {sc.n_sleepers} is below the converged range (>= "
                       f"{CONVERGED_SLEEPERS}): the wheel-rail forces and rail deflections are "
                       f"not converged (the motor outputs little affected); use --sleepers "
                       f"{DEFAULT_SLEEPERS}")
        if sc.modes < CONVERGED_MODES_PER_SLEEPER * sc.n_sleepers:
            out.append(f"n_modes = {sc.modes} is below {CONVERGED_MODES_PER_SLEEPER} rail modes per "
                       f"sleeper ({CONVERGED_MODES_PER_SLEEPER * sc.n_sleepers} for "
                       f"{sc.n_sleepers} sleepers): the wheel-rail forces and sleeper forces are not "
                       f"converged; use the default {DEFAULT_MODES_PER_SLEEPER} per sleeper "
                       f"(--modes {DEFAULT_MODES_PER_SLEEPER * sc.n_sleepers})")
    if sc.track == "slab":
        out += _slab_warnings(sc)
    if engine == "spectral":
        return out
    if sc.dt > CONVERGED_DT * (1 + 1e-9):
        out.append(f"dt = {sc.dt:g} s is above the converged range (<= {CONVERGED_DT:g} s): the "
                   "wheel-rail forces and the motor pitch acceleration are not converged (the "
                   f"motor vertical acceleration and clearance little affected); use --dt 5e-4")
    step = sc.speed * sc.dt
    for f in sc.defects[1]:
        n = f.length / step if step > 0 else float("inf")
        if n < FLAT_STEPS:
            out.append(f"the wheel flat of {f.length:g} m on wheelset {f.wheelset} spans "
                       f"{n:.1f} time steps (v dt = {step:.3g} m), fewer than the {FLAT_STEPS} "
                       "its impact force needs (the peaks vary between revolutions): use "
                       f"--dt {f.length / (FLAT_STEPS * sc.speed):.2g} or smaller")
    return out


def _slab_warnings(sc: Scenario) -> list[str]:
    out, N = [], sc.n_sleepers
    bays = CONVERGED_SLAB_BAYS[sc.slab_base]
    if N < bays:
        out.append(f"n_sleepers = {N} fastener bays is below the converged range of the slab track "
                   f"on a {sc.slab_base} base (>= {bays}, {bays * sc.params.lfs:.0f} m): the "
                   "window's ends reflect the track's waves and its receptance at the wheels "
                   "misses a long track's by more than 1 %, so the wheel-rail forces are not "
                   f"converged (the motor outputs little affected); use the default --sleepers "
                   f"{DEFAULT_SLAB_BAYS[sc.slab_base]}")
    rail = CONVERGED_SLAB_RAIL_MODES_PER_BAY * N
    if sc.modes < rail:
        out.append(f"n_modes = {sc.modes} is below {CONVERGED_SLAB_RAIL_MODES_PER_BAY:g} rail modes "
                   f"per fastener bay ({rail:g} for {N} bays): the wheel-rail forces and the motor "
                   f"pitch are not converged; use the default {DEFAULT_MODES_PER_SLEEPER} per bay "
                   f"(--modes {DEFAULT_MODES_PER_SLEEPER * N}, which the fastener-passing force "
                   "on a smooth track needs, docs/slab.md)")
    slab = CONVERGED_SLAB_MODES_PER_BAY * N
    if sc.slab_modes_resolved < slab:
        out.append(f"slab_modes = {sc.slab_modes_resolved} is below {CONVERGED_SLAB_MODES_PER_BAY:g} "
                   f"slab modes per fastener bay ({slab:g} for {N} bays): the wheel-rail forces "
                   f"are not converged; use the default {DEFAULT_SLAB_MODES_PER_BAY} per bay "
                   f"(--slab-modes {DEFAULT_SLAB_MODES_PER_BAY * N})")
    return out
