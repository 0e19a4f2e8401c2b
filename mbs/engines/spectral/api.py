"""The spectral engine's entry points: one scenario, its PSDs, a paired realisation, many designs."""
from __future__ import annotations

import time

import numpy as np

from ...excitation import irregularity
from ...analysis import motor_health
from ...analysis.outputs import SPECTRAL, has_dels, spectral_key
from ...util.cache import BoundedCache
from ...util.errors import ParameterError
from ...physics.scenario import Scenario
from ...physics.vehicle import check_support
from .linear import LINEAR_SYMBOLS, _design_split, _linear_cached, other_values
from .inputs import input_psd
from .result import SpectralResult, force_dels
from .system import LinearSystem, output_names, solve_batch

BATCH_CHUNK = 32            # designs solved together in evaluate_batch (measured: 8 and 64 are slower)


def paired_rms(sc: Scenario, seed: int, names=None, warp: bool = False,
               hysteretic: str = "exact") -> dict:
    """RMS over the scenario's statistics window of the linear response to one realisation (see
    paired_signals)."""
    t, y = paired_signals(sc, seed, names, warp, hysteretic)
    return {name: float(np.sqrt(np.mean(v ** 2))) for name, v in y.items()}


def paired_signals(sc: Scenario, seed: int, names=None, warp: bool = False,
                   hysteretic: str = "exact"):
    """The linear response to one realisation over the scenario's statistics window: the profile
    of ``seed`` (its own spectral lines, mbs.excitation.irregularity.lines) plus the unbalance, synthesised
    in time. Returns (t, {name: signal}). The time-domain engines' RMS of the same seed is the paired reference:
    their difference is what the linearisation, the averaged moving-load receptance and sleeper
    passing leave out. ``warp=True`` evaluates each line at the trapezoidal rule's warped
    frequency (2/dt) tan(w dt/2), which is what a time-domain engine at the scenario's dt
    resolves: it separates the engines' discretisation from the model differences.
    ``hysteretic``: rubber hangers' model (LinearSystem; "fitted" is the time-domain engines')."""
    if sc.profile is not None:
        raise ParameterError("paired_signals: a measured profile has no seeded spectral lines; "
                             "run it on a time-domain engine, or the spectral engine for its PSD")
    lin, values = _design_split(sc)
    system = LinearSystem(sc, values, LINEAR_SYMBOLS, lin, hysteretic=hysteretic)
    names = list(names or system.names())
    t = np.arange(sc.steps + 1) * sc.dt
    t = t[t >= sc.discard - 1e-12]
    y = {name: np.zeros(t.size) for name in names}
    if system.band is not None:
        length = sc.speed * sc.duration - irregularity.PROFILE_START + 10.0
        Om, c = irregularity.lines(sc.spectrum, length, seed, sc.wavelengths)
        keep = c != 0
        Om, c = Om[keep], sc.irregularity_scale * c[keep] * np.exp(-1j * Om[keep] * irregularity.PROFILE_START)
        w = Om * sc.speed
        w_eval = (2 / sc.dt) * np.tan(w * sc.dt / 2) if warp else w
        H = system.irregularity_transfer(w_eval[None, :])
        coef = np.array([H[name][0] * c for name in names]).T            # (lines, outputs)
        chunk = 2000
        base = np.exp(1j * np.outer(np.arange(chunk) * sc.dt, w))       # one chunk of e^{i w t}
        for start in range(0, t.size, chunk):
            k = min(chunk, t.size - start)
            block = (base[:k] @ (coef * np.exp(1j * w * t[start])[:, None])).real
            for o, name in enumerate(names):
                y[name][start:start + k] = block[:, o]
    U = system.unbalance_response((2 / sc.dt) * np.tan(sc.omega * sc.dt / 2) if warp else None)
    w_poly, Y = system.polygon_response(sc.dt if warp else None)
    for name in names:
        y[name] += (U[name][0] * np.exp(1j * sc.omega * t)).real
        for k, wk in enumerate(w_poly):
            y[name] += (Y[name][0, k] * np.exp(1j * wk * t)).real
    return t, y


def solve(sc: Scenario, hysteretic: str = "exact") -> SpectralResult:
    """One scenario on the spectral engine (the design is sc.params; ``hysteretic``: the rubber
    hangers' model with mount_model "hysteretic", "exact" K (1 + i eta), the "causal" rubber
    or the time-domain engines' "fitted" Maxwell ladder of it, mbs.physics.rubber)."""
    start = time.perf_counter()
    lin, values = _design_split(sc)
    nodes, weights, spectra, lines, rec, (w_poly, poly) = solve_batch(sc, values, LINEAR_SYMBOLS, lin,
                                                                      hysteretic=hysteretic)
    order = np.argsort(nodes[0])
    inputs = sc.inputs()
    inputs.update(engine="spectral", duration=None, dt=None, steps=None, seed=None, discard=None)
    has_wheels = "wheel1_force" in spectra
    res = SpectralResult(
        inputs=inputs, omega=nodes[0][order], weights=weights[0][order],
        spectra={k: v[0][order] for k, v in spectra.items()},
        lines={k: complex(v[0]) for k, v in lines.items()},
        static_wheel_load=sc.params.wheel_load(sc.motor_rotor == "separate") if has_wheels else None,
        wall_time_s=time.perf_counter() - start,
        receptance_tail=None if rec is None else rec.tail,
        record_length=sc.duration - sc.discard,
        harmonic_omega=w_poly, harmonics={k: v[0] for k, v in poly.items()})
    if has_wheels:                      # only the wheel-force variances: metrics() costs more
        P0 = res.static_wheel_load
        std = {i: float(np.sqrt(res.variance(f"wheel{i}_force"))) for i in range(1, 5)}
        res.warnings = validity_warnings({
            "static_wheel_load": P0, **{f"wheel{i}_force_std": v for i, v in std.items()},
            **{f"wheel{i}_contact_loss_probability": float(contact_loss_probability(P0, v))
               for i, v in std.items()}})
    from ...physics.discretisation import discretisation_warnings
    res.warnings += discretisation_warnings(sc, "spectral")
    res.warnings += sc.plausibility_warnings()
    return res


def validity_warnings(m: dict) -> list[str]:
    """The spectral model's own validity: the wheels must stay on the rail (the contact is
    linearised about the static load and never opens)."""
    p = {i: m.get(f"wheel{i}_contact_loss_probability") for i in range(1, 5)}
    worst = max((v for v in p.values() if v is not None), default=0.0)
    if worst <= CONTACT_LOSS_WARN:
        return []
    i = max((k for k in p if p[k] is not None), key=lambda k: p[k])
    return [f"outside the spectral engine's validity: the wheel force std is "
            f"{m[f'wheel{i}_force_std'] / 1e3:.3g} kN against a static load of "
            f"{m['static_wheel_load'] / 1e3:.3g} kN, a Gaussian probability of contact loss of "
            f"{worst:.2g} at wheel {i} (above {CONTACT_LOSS_WARN:g}); the linearised model keeps "
            "every wheel on the rail, so its numbers are not those of this case: use a "
            "time-domain engine (--engine newmark or exudyn)"]


def psd(sc: Scenario, f_hz, names=None, hysteretic: str = "exact") -> dict:
    """One-sided PSD (unit^2/Hz) of outputs at arbitrary frequencies f_hz (Hz) from the random
    input; the unbalance is a line, not part of it. {name: array like f_hz}."""
    lin, values = _design_split(sc)
    system = LinearSystem(sc, values, LINEAR_SYMBOLS, lin, hysteretic=hysteretic)
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    names = list(names or system.names())
    if system.band is None:
        return {name: np.zeros_like(f) for name in names}
    w = 2 * np.pi * f
    inside = (w >= system.band[0]) & (w <= system.band[1])
    S_t = np.zeros_like(w)
    S_t[inside] = input_psd(sc, w[inside])      # outside the band FRA's S(0) would be infinite
    H = system.irregularity_transfer(w[None, :])
    return {name: 2 * np.pi * S_t * np.abs(H[name][0]) ** 2 for name in names}


class BatchResult(dict):
    """{metric key: (n_d,) array} of evaluate_batch, and ``errors``: [(design index, message)]
    of the designs the engine could not solve (their values are NaN)."""
    errors: list

    def __init__(self, *args, errors=(), **kw):
        super().__init__(*args, **kw)
        self.errors = list(errors)


def _design_values(sc: Scenario, designs, symbols):
    """(symbols, (n_d, len(symbols)) array) from a sequence of dicts or an array; refuses what
    is not one of those, names the problem."""
    is_dict = [isinstance(d, dict) for d in designs] if isinstance(designs, (list, tuple)) else []
    if any(is_dict) and not all(is_dict):
        raise ParameterError("evaluate_batch: designs must be all dicts {symbol: value} or all "
                             "rows of values, not a mix")
    if symbols is None:
        if not is_dict:
            raise ParameterError("evaluate_batch: give symbols with an array of designs "
                                 "(or designs as a non-empty list of dicts)")
        symbols = tuple(sorted({k for d in designs for k in d}))
    symbols = tuple(symbols)
    dup = sorted({s for s in symbols if symbols.count(s) > 1})
    if dup:
        raise ParameterError(f"evaluate_batch: symbols must be distinct, {dup} repeated")
    if not symbols:
        raise ParameterError("evaluate_batch: no symbols to vary")
    bad = [s for s in symbols if s not in LINEAR_SYMBOLS]
    if bad:
        raise ParameterError(f"evaluate_batch varies only {LINEAR_SYMBOLS}, got {bad}")
    if is_dict:
        base = {s: getattr(sc.params, s) for s in symbols}
        try:
            values = np.array([[d.get(s, base[s]) for s in symbols] for d in designs], dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"evaluate_batch: design values must be numbers ({exc})") from None
    else:
        try:
            values = np.asarray(designs, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"evaluate_batch: designs must be numbers ({exc})") from None
        if values.ndim == 1 and values.size == len(symbols):
            values = values[None, :]
    if values.ndim != 2 or values.shape[1] != len(symbols) or values.shape[0] == 0:
        raise ParameterError(f"evaluate_batch: designs must be a non-empty (n_designs, "
                             f"{len(symbols)}) array for {symbols}, got shape {values.shape}")
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise ParameterError("design values must be finite and non-negative")
    return symbols, values


_VEHICLES = BoundedCache(16)


def _vehicle_of(sc: Scenario, symbols: tuple):
    """The vehicle of ``sc`` affine in ``symbols`` (_linear_cached), found by the values of every
    other parameter: a design search changes only the symbols, and building the zeroed
    Parameters (validated) for the lookup costs about a tenth of a spectral evaluation."""
    p = sc.params
    key = (other_values(p, symbols), sc.motor, symbols,
           sc.bending_modes, sc.motor_rotor)
    return _VEHICLES.get(key, lambda: _linear_cached(p.replace(**{s: 0.0 for s in symbols}),
                                                     sc.motor, symbols, sc.bending_modes,
                                                     sc.motor_rotor))


def _metric_keys(sc: Scenario, lin):
    """({RMS / std key: output name}, {DEL key: force name}, static sag keys) of ``sc`` on
    ``lin`` (kept per vehicle and its other parameters: the same for every design of a search).
    The DELs (hangers and rotor bearings, outputs.has_dels) are Dirlik's on the force PSD, the
    sags statics (lever arms and K)."""
    def compute():
        names = output_names(sc, lin)
        dels = {n + suffix: n for n in names if has_dels(n, SPECTRAL)
                for suffix in motor_health.DEL_SUFFIX.values()}
        hangers = any(motor_health.is_hanger_force(n) for n in names)
        sag_keys = list(motor_health.static_sag(sc.params)) if hangers else []
        return {spectral_key(n): n for n in names}, dels, sag_keys
    return _KEYS.get_for(lin, compute, key=other_values(sc.params, lin.symbols))


_KEYS = BoundedCache(32)


def evaluate_batch(sc: Scenario, designs, symbols: tuple | None = None, keys=None,
                   quadrature: str = "standard") -> BatchResult:
    """Metrics of many designs at once, vectorised over designs.

    ``designs``: a sequence of dicts {symbol: value} or an (n_d, len(symbols)) array, over the
    linear suspension symbols (LINEAR_SYMBOLS, each at most once; other values come from
    sc.params). Returns {metric key: (n_d,) array}: every RMS / std key (and the Gaussian
    ``wheel{i}_contact_loss_probability``), or only ``keys`` (e.g. the three the environment's
    objective uses), which is faster as only those outputs are computed. A design the engine
    cannot solve (no static support, values too extreme) is NaN in every key and listed in the
    result's ``errors`` [(index, message)]; the others are unaffected.

    ``quadrature``: the frequency grid, "standard" (about 320 nodes a design, within 1e-4 of a
    grid five times finer; what solve() and envs.evaluate use) or "fast" (about 200 nodes,
    every value within 0.3 % of "standard"; 1.2-1.7 x its rate, measured): for a search whose
    ranking does not need the fourth digit.
    """
    from .inputs import QUADRATURES
    if quadrature not in QUADRATURES:
        raise ParameterError(f"evaluate_batch: quadrature must be one of {QUADRATURES}, got {quadrature!r}")
    from ...util.blas import single_thread
    from ...util.compile_notice import compile_notice
    symbols, values = _design_values(sc, designs, symbols)
    lin = _vehicle_of(sc, tuple(symbols))
    key_of = spectral_key
    known, dels, sag_keys = _metric_keys(sc, lin)
    outputs = None
    if keys is not None:
        unknown = [k for k in keys if k not in known and k not in dels and k not in sag_keys]
        if unknown:
            raise ParameterError(f"evaluate_batch: unknown keys {unknown}; known: "
                                 f"{', '.join(list(known) + list(dels) + sag_keys)}")
        outputs = {known[k] for k in keys if k in known} | {dels[k] for k in keys if k in dels}
    want = lambda key: keys is None or key in keys
    P0 = sc.params.wheel_load(sc.motor_rotor == "separate")

    held = (("Km1", "Km2") if sc.motor in ("elastic", "isolated") else ()) + (
        ("Kpz",) if sc.motor != "isolated" else ())     # mbs.physics.vehicle.check_support
    support = [i for i, s in enumerate(symbols) if s in held]

    def chunk_metrics(v):
        if support and not np.all(v[:, support] > 0):   # a zero hanger or primary stiffness
            if v.shape[0] > 1:
                raise ParameterError("a design without static support")   # then one by one
            check_support(sc.params.replace(**{symbols[i]: float(v[0, i]) for i in support}),
                          sc.motor)
        nodes, weights, spectra, lines, _, (w_poly, poly) = solve_batch(sc, v, symbols, lin, outputs, quadrature)
        names = [name for name in spectra if want(key_of(name))]
        out = {}
        if names:               # the wanted outputs' variances in one product, not one sum each
            S = np.stack([spectra[name] for name in names])
            var = (np.einsum("knm,nm->kn", S, weights)
                   + 0.5 * np.abs(np.stack([lines[name] for name in names])) ** 2)
            if w_poly.size:
                var += 0.5 * np.sum(np.abs(np.stack([poly[name] for name in names])) ** 2, axis=2)
            out = dict(zip(map(key_of, names), np.sqrt(var)))
        for name, S in spectra.items():
            if name + "_del" in dels and any(want(name + s) for s in motor_health.DEL_SUFFIX.values()):
                harmonic = [(sc.omega, lines[name])] + [(w, poly[name][:, k]) for k, w in enumerate(w_poly)]
                out.update({name + s: d for s, d in force_dels(nodes, weights, S, harmonic).items()
                            if want(name + s)})
        if any(want(k) for k in sag_keys):
            col = {s: v[:, i] for i, s in enumerate(symbols)}
            sag = motor_health.static_sag(sc.params, col.get("Km1", np.full(len(v), sc.params.Km1)),
                                          col.get("Km2", np.full(len(v), sc.params.Km2)),
                                          sc.motor_rotor == "separate")
            out.update({k: x for k, x in sag.items() if want(k)})
        if keys is None:
            for i in range(1, 5):
                if f"wheel{i}_force_std" in out:
                    out[f"wheel{i}_contact_loss_probability"] = contact_loss_probability(
                        P0, out[f"wheel{i}_force_std"])
        return out

    parts, errors = [], []
    with single_thread(), compile_notice("spectral"):
        for start in range(0, values.shape[0], BATCH_CHUNK):
            v = values[start:start + BATCH_CHUNK]
            try:
                parts.append(chunk_metrics(v))
                continue
            except ParameterError:
                pass                            # one design or more: solve them one at a time
            rows = []
            for k in range(v.shape[0]):
                try:
                    rows.append(chunk_metrics(v[k:k + 1]))
                except ParameterError as exc:
                    errors.append((start + k, str(exc)))
                    rows.append(None)
            template = next((r for r in rows if r is not None), None)
            if template is None:
                template = chunk_metrics(np.array([[getattr(sc.params, s) for s in symbols]]))
            parts.append({key: np.concatenate([r[key] if r is not None else np.full(1, np.nan)
                                               for r in rows]) for key in template})
    return BatchResult({k: np.concatenate([p[k] for p in parts]) for k in parts[0]}, errors=errors)


CONTACT_LOSS_WARN = 1e-3    # Gaussian probability of contact loss above which the spectral result is flagged


def contact_loss_probability(P0, sigma):
    """Phi(-P0 / sigma): the probability that a Gaussian wheel force of mean P0 (the static
    load) and standard deviation sigma falls below zero, the wheel leaving the rail, which the
    linearised, always-in-contact model cannot represent."""
    from scipy.special import ndtr
    sigma = np.asarray(sigma, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(sigma > 0, ndtr(-P0 / np.where(sigma > 0, sigma, 1.0)), 0.0)
