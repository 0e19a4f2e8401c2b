"""What the trade-off studies share: the design rules (objective, constraints, penalty, damper
cost), the metrics they read, the design spaces (mbs.physics.mounts), the spectral evaluator of
one scenario (with the hangers' rubber as the viscous stand-in or hysteretic, the Scenario's
``mount_model``), the CMA-ES search and the record of one design (schema.DesignResult).

SPEEDS, ROBUST_SPECTRA and SPREAD are read as ``common.NAME`` at call time by the other modules
(not imported by value), so one assignment here changes them for the whole study (a test's
smaller run does that).
"""
from __future__ import annotations

import math

import numpy as np

from envs.evaluation import conditions_of
from envs.motor_suspension import SIGMA_METRICS, on_bound
from envs.objective import Objective, score_arrays
from mbs import Parameters
from mbs.engines import spectral
from mbs.physics import mounts, rubber
from studies.tradeoffs.schema import DesignResult, MountRecord

SYMBOLS = ("Km1", "Km2", "Cm1", "Cm2")
RUBBER_SYMBOLS = SYMBOLS + ("eta1", "eta2")     # what the engines get with mount_model="hysteretic"
DEFAULT_BOUNDS = {s: mounts.BOUNDS[s] for s in SYMBOLS}
SPEEDS = (200.0, 250.0, 300.0, 350.0)
SPACES = mounts.MOUNTS
FRAME_KEYS = ("frame1_z_acc_rms", "frame1_motor1_km1_z_acc_rms", "frame1_motor1_km2_z_acc_rms",
              "frame1_motor2_km1_z_acc_rms", "frame1_motor2_km2_z_acc_rms")
DEL_KEYS = ("motor1_km1_force_del", "motor1_km2_force_del", "motor2_km1_force_del", "motor2_km2_force_del")
OTHER_KEYS = ("frame1_pitch_acc_rms", "motor1_km1_force_del_m3", "motor1_km2_force_del_m3",
              "motor1_km1_force_std", "motor1_km2_force_std", "motor1_bearing_force_std",
              "wheel1_force_std", "motor1_km1_travel_rms", "motor1_km2_travel_rms",
              "motor1_km1_static_sag", "motor1_km2_static_sag", "motor2_km1_travel_rms",
              "motor2_km2_travel_rms", "carbody_z_acc_rms", "carbody_bogie1_z_acc_rms")
KEYS = tuple(SIGMA_METRICS) + FRAME_KEYS + DEL_KEYS + OTHER_KEYS
# The design rules of the constrained optimum. Ratios are to Table 1 at the same speed; the
# travel limits are assumptions of this study: a rubber mount's static deflection of a few mm
# (5 mm) and a dynamic travel whose 3-sigma stays within +-3 mm of it (RMS 1 mm).
CONSTRAINTS = {**{k: 1.1 for k in FRAME_KEYS}, **{k: 1.0 for k in DEL_KEYS},
               "wheel1_force_std": 1.05,
               "motor1_km1_static_sag": "5 mm", "motor1_km2_static_sag": "5 mm",
               **{f"motor{i}_{t}_travel_rms": "1 mm" for i in (1, 2) for t in ("km1", "km2")}}
MOTOR_OBJECTIVE = {k: 1.0 / 3.0 for k in SIGMA_METRICS}
PENALTY = 10.0
# The hydraulic damper's price, an assumption of this study: 0.005 of the motor objective per
# kN s/m of Ch1 + Ch2 (the viscous optimum's ~10 kN s/m would cost 0.05, about a sixth of its gain).
DAMPER_COST = 0.005
# Robust design: the scenario set
ROBUST_SPECTRA = ("german-low", "german-high", "cn-hsr", "fra-6")
PERTURBED = ("Mm", "Jm", "Kmb", "L1", "L2", "Kpz", "Cpz")
SPREAD = 0.2
ROBUST_K = 2.0          # robust objective = mean + ROBUST_K * std over the scenario set
SMALL_DAMPER = 200.0    # N s/m: the hydraulic damper added to the elastomer robust optimum as a start

QUICK_NOTE = ("QUICK RUN (--quick): smoke-test sizes (small searches and hypercubes, one seed, "
              "Newmark only); not results. The full run: python -m studies.suspension_tradeoffs.")


# --- the design spaces ----------------------------------------------------------------------
class Space:
    """One mount technology's design box (log scale) and its map to Km1, Km2, Cm1, Cm2."""

    def __init__(self, mount: str, damper_cost: float = 0.0):
        self.mount = mounts.check_mount(mount)
        self.vars = mounts.VARIABLES[mount]
        self.lo = np.log10([mounts.BOUNDS[v][0] for v in self.vars])
        self.hi = np.log10([mounts.BOUNDS[v][1] for v in self.vars])
        self.damper_cost = damper_cost if mount == "hydraulic" else 0.0

    def bounds(self) -> dict:
        return {v: mounts.BOUNDS[v] for v in self.vars}

    def to_values(self, u: np.ndarray) -> np.ndarray:
        return 10 ** (self.lo + np.clip(u, 0.0, 1.0) * (self.hi - self.lo))

    def to_unit(self, values: np.ndarray) -> np.ndarray:
        return (np.log10(values) - self.lo) / (self.hi - self.lo)

    def start(self, p: Parameters) -> dict:
        """Where a search starts: Table 1 (viscous), the rubber-damped Table 1 (elastomer), it
        with Table 1's 100 N s/m as the hydraulic damper (hydraulic)."""
        if self.mount == "viscous":
            return {s: getattr(p, s) for s in SYMBOLS}
        d = mounts.rubber_baseline(p)
        return {**d, "Ch1": p.Cm1, "Ch2": p.Cm2} if self.mount == "hydraulic" else d

    def physical(self, X: np.ndarray, p: Parameters) -> np.ndarray:
        """(n, 4) Km1, Km2, Cm1, Cm2 of designs X (n, len(vars)) on the vehicle p (mbs.physics.mounts)."""
        if self.mount == "viscous":
            return X
        col = dict(zip(self.vars, X.T))
        zero = np.zeros(len(X))
        c1, c2, _, _ = mounts.damping(self.mount, col["Km1"], col["Km2"], col["eta1"], col["eta2"],
                                      col.get("Ch1", zero), col.get("Ch2", zero),
                                      p.Mm, p.Jm, p.L1, p.L2)
        return np.column_stack([col["Km1"], col["Km2"], c1, c2])

    def engine_values(self, X: np.ndarray, p: Parameters, mount_model: str = "viscous") -> np.ndarray:
        """What the engines get for designs X (n, len(vars)) with the hangers' ``mount_model``:
        the viscous stand-in's (n, 4) Km1, Km2, Cm1, Cm2 (physical), or with "hysteretic" the
        (n, 6) RUBBER_SYMBOLS, the loss factors as the rubber's (mbs.physics.mounts.to_parameters,
        design by design; a viscous design's are 0, a plain spring beside its Cm)."""
        if mount_model == "viscous":
            return self.physical(X, p)
        rubber.check_mount_model(mount_model)
        rows = []
        for x in X:
            over, _ = mounts.to_parameters(self.mount, self.design(x), p, mount_model=mount_model)
            if over.get("f_Km", 0.0) != p.f_Km:     # the batch carries no per-design f_Km
                raise ValueError(f"the rubber's reference f_Km = {over['f_Km']} Hz differs from the "
                                 f"vehicle's {p.f_Km} Hz: search with the pitch reference")
            rows.append([over.get(s, 0.0) for s in RUBBER_SYMBOLS])
        return np.array(rows, dtype=float).reshape(len(X), len(RUBBER_SYMBOLS))

    def from_physical(self, phys: dict, p: Parameters, damper_first: bool = False) -> dict:
        """The design of this space nearest to a Km1, Km2, Cm1, Cm2 design (a search's start):
        the loss factors that give its Cm (within their box), the rest in a hydraulic damper.
        ``damper_first`` (hydraulic): the lowest loss factor, the damping in the damper (a fixed
        Cm, as the viscous design has, where rubber's follows the mount's frequency)."""
        if self.mount == "viscous":
            return {s: float(phys[s]) for s in SYMBOLS}
        f, _ = mounts.reference_hz(phys["Km1"], phys["Km2"], p.Mm, p.Jm, p.L1, p.L2)
        w = 2 * math.pi * f
        lo, hi = mounts.BOUNDS["eta1"]
        if damper_first and self.mount == "hydraulic":
            hi = lo
        d = {"Km1": float(phys["Km1"]), "Km2": float(phys["Km2"])}
        for i in (1, 2):
            eta = min(max(phys[f"Cm{i}"] * w / phys[f"Km{i}"], lo), hi)
            d[f"eta{i}"] = eta
            if self.mount == "hydraulic":
                d[f"Ch{i}"] = max(mounts.BOUNDS[f"Ch{i}"][0], phys[f"Cm{i}"] - eta * phys[f"Km{i}"] / w)
        return d

    def cost(self, X: np.ndarray) -> np.ndarray:
        if self.mount != "hydraulic" or not self.damper_cost:
            return np.zeros(len(X))
        col = dict(zip(self.vars, X.T))
        return self.damper_cost * (col["Ch1"] + col["Ch2"]) / 1e3

    def design(self, x: np.ndarray) -> dict:
        return dict(zip(self.vars, map(float, x)))


def spaces() -> dict:
    return {m: Space(m, DAMPER_COST) for m in SPACES}


def table1_row(p: Parameters) -> np.ndarray:
    return np.array([[getattr(p, s) for s in SYMBOLS]])


TABLE1 = table1_row(Parameters())


class Evaluator:
    """Spectral metrics of designs under one scenario (speed, spectrum, base parameters, the
    hangers' ``mount_model``: "viscous", the stand-in Cm = eta K / omega_ref, or "hysteretic",
    K (1 + i eta) exactly), normalised by the Table 1 design in that scenario (one cached
    vehicle). Table 1's hangers have no loss factor, so its normalisation is the same under
    either model."""

    def __init__(self, speed: float, spectrum: str | None = None, params: tuple = (),
                 mount_model: str = "viscous"):
        self.speed, self.spectrum = speed, spectrum
        self.mount_model = rubber.check_mount_model(mount_model)
        self.sc = conditions_of(engine="spectral", speed_kmh=speed, irregularity=spectrum,
                                params=params, mount_model=mount_model).base_scenario(0)
        self.p = self.sc.params
        self.baseline = {k: float(v[0]) for k, v in self.metrics(table1_row(self.p)).items()}
        self.count = 0

    def metrics(self, values: np.ndarray) -> dict:
        """Metrics of (n, 4) SYMBOLS or, hysteretic, (n, 6) RUBBER_SYMBOLS designs."""
        values = np.asarray(values, dtype=float)
        symbols = SYMBOLS if values.shape[1] == len(SYMBOLS) else RUBBER_SYMBOLS
        if symbols == RUBBER_SYMBOLS and self.mount_model == "viscous":
            raise ValueError("loss factors reach the engines with mount_model='hysteretic' only")
        return spectral.evaluate_batch(self.sc, values, symbols, keys=list(KEYS))

    def space_metrics(self, space: Space, X: np.ndarray) -> dict:
        return self.metrics(space.engine_values(X, self.p, self.mount_model))

    def score(self, space: Space, X: np.ndarray, obj: Objective) -> dict:
        """score_arrays of designs X of ``space``, with the damper cost: total = objective +
        penalty + cost."""
        self.count += len(X)
        s = score_arrays(obj, self.space_metrics(space, X), self.baseline)
        s["cost"] = space.cost(X)
        s["total"] = s["total"] + s["cost"]
        return s

    def objectives(self, values: np.ndarray) -> tuple[np.ndarray, dict]:
        """(n, 4) [motor, frame, DEL, wheel] normalised, and the metrics (viscous values)."""
        self.count += len(values)
        m = self.metrics(values)
        b = self.baseline
        motor = sum(m[k] / b[k] for k in SIGMA_METRICS) / 3.0
        frame = np.max([m[k] / b[k] for k in FRAME_KEYS], axis=0)
        dels = np.max([m[k] / b[k] for k in DEL_KEYS], axis=0)
        wheel = m["wheel1_force_std"] / b["wheel1_force_std"]
        return np.column_stack([motor, frame, dels, wheel]), m


# --- single-objective optima (CMA-ES) ---------------------------------------------------------
def cma_minimise(fun, x0: np.ndarray, budget: int, seed: int, sigma: float = 0.25, popsize: int = 16):
    """(best unit-cube point, its value) of fun((n, d) unit points) -> (n,) by CMA-ES in [0, 1]^d."""
    import cma
    es = cma.CMAEvolutionStrategy(np.clip(x0, 0.02, 0.98), sigma,
                                  {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9,
                                   "maxfevals": budget, "popsize": popsize})
    x0 = np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
    best = (float(np.asarray(fun(x0[None, :]), dtype=float)[0]), x0.copy())     # the start counts too
    while not es.stop():
        X = np.array(es.ask())
        f = np.asarray(fun(X), dtype=float)
        es.tell(list(X), f.tolist())
        k = int(np.argmin(f))
        if f[k] < best[0]:
            best = (float(f[k]), X[k].copy())
    return best[1], best[0]


def describe(ev: Evaluator, space: Space, X: np.ndarray, obj: Objective) -> DesignResult:
    """One design (X (1, d)) of a space under ev: its variables, the Km, Cm it means, objective,
    penalty, cost, margins, bound flags, every metric."""
    s = ev.score(space, X, obj)
    m = {k: float(x[0]) for k, x in ev.space_metrics(space, X).items()}
    design = space.design(X[0])
    phys, record = mounts.to_parameters(space.mount, design, ev.p, mount_model=ev.mount_model)
    names = SYMBOLS if ev.mount_model == "viscous" else RUBBER_SYMBOLS
    return DesignResult(design=design, physical={k: float(phys.get(k, 0.0)) for k in names},
                        mount=MountRecord(**record), total=float(s["total"][0]),
                        objective=float(s["objective"][0]), penalty=float(s["penalty"][0]),
                        cost=float(s["cost"][0]), feasible=bool(s["feasible"][0]),
                        margins={k: float(x[0]) for k, x in s["margins"].items()},
                        on_bound=on_bound(design, space.bounds()), metrics=m)


def cma_optimum(ev: Evaluator, space: Space, obj: Objective, budget: int, seed: int) -> DesignResult:
    """The optimum of ``obj`` (with its penalty and the space's cost) in ``space`` under ev, by
    CMA-ES from the space's start."""
    x0 = space.to_unit(np.array([[space.start(ev.p)[v] for v in space.vars]]))[0]
    u, best = cma_minimise(lambda U: ev.score(space, space.to_values(U), obj)["total"], x0, budget, seed)
    return describe(ev, space, space.to_values(u[None, :]), obj)


def damping_ratios(phys: dict, p: Parameters | None = None) -> tuple[float, float]:
    """(zeta bounce, zeta pitch) of the motor on its hangers with the frame held, bounce and
    pitch taken uncoupled: C / (2 sqrt(K M)) with K, C summed (bounce) or about the motor's centre
    (pitch, lever arms L1, L2)."""
    p = p or Parameters()
    Kb, Cb = phys["Km1"] + phys["Km2"], phys["Cm1"] + phys["Cm2"]
    Kp = phys["Km1"] * p.L1 ** 2 + phys["Km2"] * p.L2 ** 2
    Cp = phys["Cm1"] * p.L1 ** 2 + phys["Cm2"] * p.L2 ** 2
    return Cb / (2 * math.sqrt(Kb * p.Mm)), Cp / (2 * math.sqrt(Kp * p.Jm))



def pyplot():
    """matplotlib.pyplot on the file-only Agg backend (the study runs headless)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt
