"""Is the Euler-Bernoulli rail valid for a run? The highest frequency its excitation reaches,
against the rail's band (``mbs.physics.rail.EB_RAIL_BAND_HZ``, docs/rail.md).

The excitation's highest frequency f_exc (Hz) at speed v (m/s), per input:

* random or measured profile band-limited to wavelengths >= l_min: v / l_min;
* cosine rail dip or rounded wheel flat of length l (a raised-cosine pulse of duration l / v):
  2 v / l, the end of its spectrum's main lobe;
* wheel polygon of order n on a wheel of radius R: n v / (2 pi R);
* dipped joint (a V, a slope discontinuity) and sharp wheel flat (an impact): no upper bound;
  their P1 force lies in the 500-1500 Hz band where the pinned-pinned resonance is.

A run on the Euler-Bernoulli rail with f_exc above the band warns (and ``outside_validity``).
"""
from __future__ import annotations

import math

from .rail import eb_rail_warning
from .scenario import Scenario


def excitation_frequency(sc: Scenario) -> float:
    """The highest frequency (Hz) the run's excitation reaches (inf for an impact or a kink)."""
    v = sc.speed
    out = 0.0
    has_profile = sc.profile is not None or (sc.spectrum != "none" and sc.irregularity_scale != 0)
    if has_profile and sc.wavelengths:
        out = v / float(sc.wavelengths[0])
    dips, flats, polygons = sc.defects
    for d in dips:
        out = max(out, math.inf if d.shape == "joint" else 2.0 * v / d.length)
    for f in flats:
        out = max(out, 2.0 * v / f.length if f.shape == "rounded" else math.inf)
    for q in polygons:
        out = max(out, q.order * v / (2.0 * math.pi * sc.params.R))
    return out


def rail_warnings(sc: Scenario) -> list[str]:
    """A warning if the run uses the Euler-Bernoulli rail above its band (empty otherwise)."""
    if sc.track == "rigid":
        return []
    f = excitation_frequency(sc)
    what = "the excitation (a dipped joint or a sharp wheel flat: broadband)" if math.isinf(f) \
        else "the excitation"
    return eb_rail_warning(sc.rail, f, what)
