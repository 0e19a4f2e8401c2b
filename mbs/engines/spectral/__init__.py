"""Spectral engine: the ensemble RMS of every output of the linearised model, in milliseconds.

The third independent method of the project, and the screening engine of the design search. It
solves the coupled model in the frequency domain, linearised about the static equilibrium:

* vehicle: the same matrices M, C, K (all motor options), on the four contact springs
  kH = 1.5 P0^(1/3) / G (the Hertz tangent at the static load; contact kept closed);
* track: its 4 x 4 receptance R(w) at the wheels, the rail deflection under wheel i per unit
  harmonic force at wheel j, *under moving loads*: the travelling window of the time-domain
  engines (``mbs.physics.track``, in its block-diagonal basis) is run alone with a unit impulse at one
  moving wheel and the rail deflection recorded under all four moving wheels; the impulse
  responses, averaged over eight start positions within a sleeper bay, are Fourier transformed.
  This is once per track and speed, independent of the vehicle design, and cached (in memory
  and on disk). The integration uses the trapezoidal rule with a fine step; its frequency
  warping is undone exactly (the trapezoidal rule is the bilinear map s = (2/h)(z-1)/(z+1));
* random input (pseudo-excitation method, Lin Jiahao): the wheels see one profile with lags
  tau_i = (offset of wheel i) / v, so the input cross-spectrum has rank one and a single
  pseudo-harmonic input sqrt(S_t(w)) exp(-i w tau_i) gives every output's PSD as |H p|^2, with
  S_t(w) = S(w / v) / v the temporal one-sided PSD of the spatial one over the scenario's band;
* rotor unbalance: the harmonic response at the rotor speed, |A|^2 / 2 added to each variance;
* wheel polygons (``mbs.excitation.defects``): deterministic harmonic inputs at their wheels, z_v,i =
  Re(-A exp(i (phi0 - n offset_i / R)) exp(i w t)) at w = n v / R, each order one line added to
  the variance like the unbalance (a line at the rotor speed adds to the unbalance coherently);
* the irregularity amplitude scale S multiplies the input PSD by S^2.

Rail dips and wheel flats are local, non-stationary inputs that no stationary spectral method
represents: scenarios with them are refused (ParameterError).

With the vehicle on the contact springs, K' = K + kH W^T W, and the effective input at the
wheels u = z_v + z_r (irregularity plus rail deflection), the wheel-force fluctuation is
p = kH (kH H' - I) u, x = kH G' W^T u, z_r = R p, so that (I - kH R (kH H' - I)) u = z_v:
a 4 x 4 solve per frequency, with G' = (K' - w^2 M + i w C)^-1 and H' = W G' W^T from the
vehicle's complex modes. The variance integrals use Gauss-Legendre panels over the band, refined
around the lightly damped vehicle modes (the motor modes have damping ratios of a few 1e-3).

Outputs: every RMS metric of the time-domain engines plus ``wheel{i}_force_std``; maxima are not
defined by a spectral method and are left out. Validation: ``docs/spectral.md``.
"""
from __future__ import annotations

from .api import BATCH_CHUNK, evaluate_batch, paired_rms, paired_signals, psd, solve
from .inputs import frequency_grid, input_psd, polygon_inputs
from .linear import (LINEAR_SYMBOLS, LinearVehicle, _design_split, _linear_cached,
                     linear_vehicle, output_rows)
from .receptance import (RECEPTANCE_DT, RECEPTANCE_LENGTH, RECEPTANCE_POSITIONS,
                         RECEPTANCE_RESOLUTION, RECEPTANCE_VERSION, _MEMORY, Receptance, cache_dir,
                         cache_info, clear_cache, track_receptance)
from .result import SpectralResult
from .system import HYSTERETIC_OPTIONS, LinearSystem, solve_batch
from ..protocol import EngineBase, Option, Refusal


class SpectralEngine(EngineBase):
    """The registry's spectral engine (mbs.engines.protocol.Engine): seed-free (the ensemble
    values), no time histories; what the command line refuses for it. Its one run option,
    ``hysteretic``, is the rubber hangers' model with mount_model "hysteretic"."""
    name = "spectral"
    seed_free = True
    time_domain = False
    _NO_STEPS = ("the spectral engine works in the frequency domain and has no time integration; "
                 "leave {names} out (or use a time-domain engine)")
    refusals = (
        Refusal(("wheel_flats", "rail_dips"),
                "local defects are not stationary inputs, which is all the spectral engine "
                "represents; use --engine newmark or exudyn"),
        Refusal(("output",), "the spectral engine computes expected RMS values and PSDs, not "
                             "time histories; use --json or --plot (or a time-domain engine)"),
        Refusal(("dt",), _NO_STEPS), Refusal(("newmark_beta",), _NO_STEPS),
        Refusal(("newmark_gamma",), _NO_STEPS),
    )

    options = (
        Option("hysteretic", default="exact", choices=HYSTERETIC_OPTIONS, cli="--hysteretic",
               metavar="|".join(HYSTERETIC_OPTIONS),
               help="with --mount-model hysteretic: the hangers' K (1 + i eta) exactly (default), "
                    "the causal rubber of the same loss factor (storage Km at f_Km, rising with "
                    "frequency), or the time-domain engines' Maxwell ladder of it (mbs.physics.rubber)"),
    )

    def run(self, scenario, progress: bool | None = None, hysteretic: str = "exact"):
        """The SpectralResult of ``scenario`` (milliseconds: no progress bar)."""
        return solve(scenario, hysteretic)


ENGINE = SpectralEngine()
