"""The linearised coupled model for a stack of designs: the vehicle's modes on the contact
springs, the track receptance at the wheels, and the transfer functions to every output."""
from __future__ import annotations

import numba
import numpy as np

from ...physics import contact
from ...analysis import motor_health
from ...physics.contact import solve_small
from ...util.cache import BoundedCache
from ...util.errors import ParameterError
from ...physics.scenario import Scenario, wheel_offsets
from .inputs import _band, _check_stationary, frequency_grid, input_psd, polygon_inputs
from ...physics import mounts, rubber
from .linear import (LINEAR_SYMBOLS, LinearVehicle, _linear_cached, _modal, linear_vehicle,
                     other_values, output_rows)
from .receptance import interpolate_at, track_receptance


@numba.njit(cache=True)
def _interface_at(R, Hp, zv, kH, A, X, b, u, P):
    """One design and frequency: X = kH H' - I, (I - kH R X) u = z_v, P = kH X u (4 x 4; R the
    track's receptance at the wheels, H' the vehicle's on its contact springs; A, X, b work
    arrays; compiled, since numpy's batched 4 x 4 products and solves cost more in overhead)."""
    n = zv.shape[0]
    for i in range(n):
        for j in range(n):
            X[i, j] = kH * Hp[i, j] - (1.0 if i == j else 0.0)
    for i in range(n):
        for j in range(n):
            acc = 1.0 + 0j if i == j else 0j
            for k in range(n):
                acc -= kH * R[i, k] * X[k, j]
            A[i, j] = acc
        b[i] = zv[i]
    solve_small(A, b, u)
    for i in range(n):
        acc = 0j
        for k in range(n):
            acc += X[i, k] * u[k]
        P[i] = kH * acc


@numba.njit(cache=True)
def _wheel_interface(Rw, Hp, zv, kH, u, P):
    """_interface_at per design and frequency of Rw, Hp (n_d, m, 4, 4) and zv (n_d, m, 4)."""
    n = zv.shape[-1]
    A = np.empty((n, n), dtype=np.complex128)
    X = np.empty((n, n), dtype=np.complex128)
    b = np.empty(n, dtype=np.complex128)
    for d in range(zv.shape[0]):
        for m in range(zv.shape[1]):
            _interface_at(Rw[d, m], Hp[d, m], zv[d, m], kH, A, X, b, u[d, m], P[d, m])


@numba.njit(cache=True)
def _modal_transfer(w, lam, modes, offs, AB, beta, U, CV, acc, zv, kH, R, r_step, r_dt, Y, P):
    """The wheel inputs zv (n_d, m, 4) at frequencies w (n_d, m) rad/s through the vehicle's
    modes lam (n_d, 2n), on the track of receptance grid R (None: rigid), all in the wheels'
    orthonormal basis U (4 x 4, modal_blocks): R holds U^T R U (see receptance.interpolate_at).
    The modes modes[q]:modes[q+1] of block q have U^T W v_r = alpha_r and l_r W^T U = beta_r^T on the basis
    columns offs[q]:offs[q+1] only, AB_r = alpha_r beta_r^T (n_d, 2n, k, k), CV_r = Cout v_r
    (n_d, 2n, n_out). U^T H' U = blockdiag_q(sum_{r in q} AB_r / (i w - lam_r)); the wheel
    interface (_interface_at) in that basis gives u' = U^T (z_v + z_r) and the wheel forces
    P = U P' (n_d, m, 4); the outputs Y = kH sum_r CV_r (beta_r . u'_q) / (i w - lam_r), times
    -w^2 where ``acc`` (n_d, m, n_out). One pass per frequency, no (n_d, m, 2n) temporaries; a
    fore-aft symmetric vehicle has two blocks of k = 2 (the wheels' symmetric and antisymmetric
    patterns): a quarter of the 4 x 4 products per mode of the plain modal sum."""
    n_d, m_n = w.shape
    nr = lam.shape[1]
    n_out = CV.shape[2]
    nb = offs.shape[0] - 1
    ip = np.empty(nr, dtype=np.complex128)
    cr = np.empty(nr, dtype=np.complex128)
    Hp = np.zeros((4, 4), dtype=np.complex128)
    Rw = np.zeros((4, 4), dtype=np.complex128)
    A = np.empty((4, 4), dtype=np.complex128)
    X = np.empty((4, 4), dtype=np.complex128)
    b = np.empty(4, dtype=np.complex128)
    z = np.empty(4, dtype=np.complex128)
    u = np.empty(4, dtype=np.complex128)
    Pu = np.empty(4, dtype=np.complex128)
    for d in range(n_d):
        for m in range(m_n):
            wm = w[d, m]
            if m > 0 and wm == w[d, m - 1]:         # a repeated node (frequency_grid's padding)
                for i in range(4):
                    P[d, m, i] = P[d, m - 1, i]
                for o in range(n_out):
                    Y[d, m, o] = Y[d, m - 1, o]
                continue
            for r in range(nr):                     # 1 / (i w - lam) without complex division
                zr = -lam[d, r].real
                zi = wm - lam[d, r].imag
                s2 = 1.0 / (zr * zr + zi * zi)
                ip[r] = complex(zr * s2, -zi * s2)
            Hp[:] = 0j
            for q in range(nb):                     # scalar accumulators: no stores per mode
                o0, ko = offs[q], offs[q + 1] - offs[q]
                for i in range(ko):
                    for j in range(ko):
                        s = 0j
                        for r in range(modes[q], modes[q + 1]):
                            s += ip[r] * AB[d, r, i, j]
                        Hp[o0 + i, o0 + j] = s
            if R is not None:
                interpolate_at(R, r_step, r_dt, wm, Rw)
            for i in range(4):
                s = 0j
                for j in range(4):
                    s += U[j, i] * zv[d, m, j]
                z[i] = s
            _interface_at(Rw, Hp, z, kH, A, X, b, u, Pu)
            for i in range(4):
                s = 0j
                for j in range(4):
                    s += U[i, j] * Pu[j]
                P[d, m, i] = s
            for q in range(nb):
                o0, ko = offs[q], offs[q + 1] - offs[q]
                for r in range(modes[q], modes[q + 1]):
                    s = 0j
                    for a in range(ko):
                        s += beta[d, r, a] * u[o0 + a]
                    cr[r] = ip[r] * s
            for o in range(n_out):
                s = 0j
                for r in range(nr):
                    s += cr[r] * CV[d, r, o]
                Y[d, m, o] = s
            for o in range(n_out):
                Y[d, m, o] *= kH * (-(wm * wm) if acc[o] else 1.0)


def _modal_blocks_cached(lin: LinearVehicle):
    """modal_blocks(lin), kept per (frozen, cached) LinearVehicle."""
    return _BLOCKS.get_for(lin, lambda: modal_blocks(lin))


_BLOCKS = BoundedCache(32)


def modal_blocks(lin: LinearVehicle):
    """(mode offsets of the blocks (n_b + 1,), column offsets of the blocks (n_b + 1,), U (4, 4)):
    the modes of _modal come block by block (the symmetric then the antisymmetric coordinates of
    lin.symmetry), and the wheel displacements W v_r of block q's modes lie in the range of
    W Q_q. Where those ranges' orthonormal bases make together an orthonormal basis U of the
    four wheels (a fore-aft symmetric vehicle: rank 2 each), U is that; otherwise one block
    and U = I."""
    n = lin.M.shape[0]
    one = (np.array([0, 2 * n]), np.array([0, 4]), np.eye(4))
    if lin.symmetry is None:
        return one
    Q, n_plus = lin.symmetry
    parts = [B for B in (Q[:, :n_plus], Q[:, n_plus:]) if B.shape[1]]
    bases = []
    for B in parts:
        u, sv, _ = np.linalg.svd(lin.wheel @ B, full_matrices=False)
        bases.append(u[:, sv > 1e-10 * max(sv.max(initial=0.0), 1e-300)])
    U = np.concatenate(bases, axis=1)
    if U.shape[1] != 4 or not np.allclose(U.T @ U, np.eye(4), atol=1e-12):
        return one
    offs = np.cumsum([0] + [b.shape[1] for b in bases]).astype(np.int64)
    modes = np.cumsum([0] + [2 * B.shape[1] for B in parts]).astype(np.int64)
    return modes, offs, U


def _rows_of(sc: Scenario, lin: LinearVehicle) -> dict:
    """output_rows of ``sc`` on ``lin``'s coordinates, kept per (cached) LinearVehicle and the
    parameters other than its symbols (the rows are the bodies' and points' kinematics, which
    the suspension values do not change)."""
    p = sc.params
    geometry = tuple(v for k, v in p.__dict__.items() if k not in lin.symbols)
    return _ROWS.get_for(lin, lambda: output_rows(p, lin.coords), key=geometry)


_ROWS = BoundedCache(32)


def _output_map(sc: Scenario, lin: LinearVehicle, outputs=None):
    """(names, Cout (n_out, n) with y = Cout q, is_acc (n_out,)) of the output rows, the motor
    suspension connectors' elongations (times k + i w c for the forces, LinearSystem) and the
    hanger travels, only those in ``outputs`` if given; kept per vehicle, geometry and outputs
    (the same for every design of a search)."""
    key = (other_values(sc.params, lin.symbols), None if outputs is None else frozenset(outputs))
    names, Cout, is_acc = _OUTPUTS.get_for(lin, lambda: _new_output_map(sc, lin, outputs), key=key)
    return list(names), Cout, is_acc


_OUTPUTS = BoundedCache(64)


def _new_output_map(sc: Scenario, lin: LinearVehicle, outputs):
    """_output_map, built."""
    rows = _rows_of(sc, lin)
    forces = [(name, w) for name, w, *_ in lin.forces]
    # the relative displacement across each hanger: the force's elongation, without k + iwc
    travels = [(motor_health.travel_name(name), w) for name, w in forces
               if motor_health.is_hanger_force(name)]
    if outputs is not None:
        rows = {k: v for k, v in rows.items() if k in outputs}
        forces = [(name, w) for name, w in forces if name in outputs]
        travels = [(name, w) for name, w in travels if name in outputs]
    names = list(rows) + [name for name, _ in forces] + [name for name, _ in travels]
    Cout = np.array([rows[k][0] @ lin.T for k in rows] + [w for _, w in forces]
                    + [w for _, w in travels]).reshape(len(names), lin.T.shape[1])
    is_acc = np.array([rows[k][1] == 2 for k in rows] + [False] * (len(forces) + len(travels)),
                      dtype=bool)
    Cout.flags.writeable = is_acc.flags.writeable = False       # shared between systems
    return names, Cout, is_acc


def output_names(sc: Scenario, lin: LinearVehicle) -> list[str]:
    """The names of every output a LinearSystem of ``lin`` on ``sc`` gives (names()), without
    building it: the output rows, the motor suspension forces, the hanger travels, the wheel
    forces."""
    forces = [name for name, *_ in lin.forces]
    return (list(_rows_of(sc, lin)) + forces
            + [motor_health.travel_name(n) for n in forces if motor_health.is_hanger_force(n)]
            + ([f"wheel{i + 1}_force" for i in range(4)] if lin.has_wheels else []))


class DesignError(ParameterError):
    """Designs of a stack the engine cannot solve; ``designs`` are their indices in the stack."""

    def __init__(self, message: str, designs):
        super().__init__(message)
        self.designs = np.asarray(designs, dtype=int)


def _describe(row, symbols, p) -> str:
    """The design's values that differ from Table 1, and its zero stiffnesses."""
    from ...physics.scenario import describe_design
    return describe_design(p.replace(**dict(zip(symbols, (float(v) for v in row)))))


def _check_designs(Kp: np.ndarray, values: np.ndarray, symbols: tuple, p) -> None:
    """Refuse designs whose static stiffness (vehicle on the contact springs) is singular: a
    zero stiffness leaves a body unsupported, the linear model's numbers would mean nothing."""
    from ...physics.scenario import well_supported
    bad = np.flatnonzero(~well_supported(Kp))
    if bad.size:
        raise DesignError(f"{_describe(values[bad[0]], symbols, p)}: the static stiffness is "
                          "singular (a zero stiffness leaves a body unsupported) or its values span "
                          "too many orders of magnitude for the spectral engine", bad)


HYSTERETIC_OPTIONS = ("exact", "causal", "fitted")


def check_hysteretic(sc: Scenario, kind: str) -> None:
    """Refuses a rubber model the scenario would ignore: the causal rubber or its ladder on
    viscous hangers, and a rubber reference frequency f_Km with K (1 + i eta), which has none."""
    if kind not in HYSTERETIC_OPTIONS:
        raise ParameterError(f"hysteretic must be one of {HYSTERETIC_OPTIONS}, got {kind!r}")
    if kind != "exact" and sc.mount_model != "hysteretic":
        raise ParameterError(
            f"--hysteretic {kind}: the rubber hangers' model, with --mount-model hysteretic "
            "only; the viscous hangers would ignore it")
    f_ref = sc.params.f_Km
    if sc.mount_model == "hysteretic" and kind == "exact" and f_ref != 0.0:
        raise ParameterError(
            f"f_Km = {f_ref:g} Hz (the rubber's reference frequency, from --set or "
            "--mount-reference) acts on the causal rubber only: K (1 + i eta) has none; give "
            "--hysteretic causal or fitted, or leave f_Km at 0")


class _Rubber:
    """Rubber hangers (mount_model "hysteretic") of a stack of designs: hanger i's stiffness is
    Km_i g_i(w), g_i = 1 + i eta_i ("exact"), the causal constant-loss rubber of eta_i anchored
    at the reference frequency ("causal") or its Maxwell ladder, the time-domain engines' model
    ("fitted"; mbs.physics.rubber), where the vehicle's K holds Km_i: the dynamic stiffness gains
    sum_i Km_i (g_i(w) - 1) P_i, P_i the hangers' stiffness pattern (dK / dKm_i)."""

    def __init__(self, sc: Scenario, values: np.ndarray, symbols: tuple, lin: LinearVehicle,
                 kind: str):
        p = sc.params
        get = lambda s: (values[:, symbols.index(s)] if s in symbols  # noqa: E731
                         else np.full(values.shape[0], float(getattr(p, s))))
        self.kind = kind
        self.Km = {1: get("Km1"), 2: get("Km2")}
        self.eta = {1: get("eta1"), 2: get("eta2")}
        for i in (1, 2):
            for e in self.eta[i]:
                rubber.check_loss_factor(f"eta{i}", e)
        rest = p.replace(**{s: 0.0 for s in LINEAR_SYMBOLS})
        pattern = _linear_cached(rest, sc.motor, ("Km1", "Km2"), sc.bending_modes, sc.motor_rotor)
        self.P = {1: pattern.dK[0], 2: pattern.dK[1]}
        self.f_ref = np.asarray(mounts.rubber_reference_hz(p, self.Km[1], self.Km[2]), dtype=float)
        w_ref = 2 * np.pi * self.f_ref
        self.C_equivalent = sum((self.eta[i] * self.Km[i] / w_ref)[:, None, None] * self.P[i]
                                for i in (1, 2))
        self.ladders = ({i: [rubber.hanger_ladder(float(e), float(f)) for e, f in zip(self.eta[i], self.f_ref)]
                         for i in (1, 2)} if kind == "fitted" else None)

    def g(self, i: int, w: np.ndarray) -> np.ndarray:
        """g_i at w (n_d, m) rad/s: the hanger's stiffness over Km_i."""
        if self.kind == "exact":
            return np.broadcast_to(1.0 + 1j * self.eta[i][:, None], w.shape)
        if self.kind == "causal":
            return rubber.constant_loss(self.eta[i][:, None], w / (2 * np.pi), self.f_ref[:, None])
        return np.array([lad.stiffness_at(w[d]) for d, lad in enumerate(self.ladders[i])])

    def correction(self, w: np.ndarray) -> np.ndarray:
        """sum_i Km_i (g_i(w) - 1) P_i, (n_d, m, n, n) for w (n_d, m)."""
        return sum(((self.g(i, w) - 1.0) * self.Km[i][:, None])[..., None, None] * self.P[i]
                   for i in (1, 2))

    def gain(self, name: str, w) -> np.ndarray:
        """g_i of the hanger force signal ``name`` (motor{j}_km{i}_force) at w (n_d,) or (n_d, m)."""
        i = 1 if name.split("_")[1] == "km1" else 2
        w = np.asarray(w, dtype=float)
        return self.g(i, w.reshape(w.shape[0], -1)).reshape(w.shape)


class LinearSystem:
    """The linearised coupled model of a scenario for a stack of designs: the vehicle's complex
    modes on the contact springs, the track's moving-load receptance, and the transfer
    functions from the irregularity and the unbalance to every output."""

    def __init__(self, sc: Scenario, values: np.ndarray, symbols: tuple,
                 lin: LinearVehicle | None = None, outputs=None, hysteretic: str = "exact"):
        """``outputs``: output names to compute (default all; the wheel forces always come out
        of the wheel interface): a design search that needs three of them runs ~1.5x faster.
        ``hysteretic`` (with sc.mount_model "hysteretic"): "exact", the hangers' K (1 + i eta)
        at every frequency; "causal", the causal constant-loss rubber of the same loss factor
        whose storage stiffness is Km at the reference frequency; or "fitted", the time-domain
        engines' Maxwell ladder of it (mbs.physics.rubber) in the frequency domain, exactly."""
        p = sc.params
        _check_stationary(sc)
        self.sc = sc
        self.lin = lin = lin or linear_vehicle(p, sc.motor, symbols, sc.bending_modes,
                                              sc.motor_rotor)
        values = np.atleast_2d(np.asarray(values, dtype=float))
        self.n_d = values.shape[0]
        K, self.C = lin.matrices(values)
        self.M = lin.M
        W = lin.wheel
        G = contact.contact_constant(p.R, sc.tread)
        self.kH = kH = contact.linearised_stiffness(p.wheel_load(sc.motor_rotor == "separate"), G) if lin.has_wheels else 0.0
        self.Kp = K + kH * (W.T @ W)[None]
        _check_designs(self.Kp, values, symbols, p)
        check_hysteretic(sc, hysteretic)
        self.rubber = _Rubber(sc, values, symbols, lin, hysteretic) if sc.mount_model == "hysteretic" else None
        # the modes: of the viscous hangers, or of the rubber's equivalent viscous damping at the
        # mount's reference frequency (they only place the quadrature's panels then: the
        # responses come from the rubber's own dynamic stiffness, _direct_transfer)
        C_modes = self.C if self.rubber is None else self.C + self.rubber.C_equivalent
        with np.errstate(all="ignore"):
            self.lam, self.Vx, self.L = _modal(self.Kp, C_modes, self.M, lin.symmetry)
            # the modal form is checked against a direct solve at one frequency per design
            w_chk = 2 * np.pi * 7.3
            G_direct = np.linalg.inv(self.Kp - w_chk**2 * self.M + 1j * w_chk * C_modes)
            G_modal = (self.Vx * (1.0 / (1j * w_chk - self.lam))[:, None, :]) @ self.L
            err = (np.abs(G_modal - G_direct).max(axis=(1, 2))
                   / np.abs(G_direct).max(axis=(1, 2)))
        bad = np.flatnonzero(~(err <= 1e-6))
        if bad.size:
            raise DesignError(
                f"the vehicle's modal decomposition is inaccurate (error {err[bad[0]]:.1e}) for "
                f"{_describe(values[bad[0]], symbols, p)}: values this extreme are outside what "
                "the spectral engine resolves", bad)
        self.force_kc = lin.force_coefficients(values, outputs)
        self.out_names, self.Cout, self.is_acc = _output_map(sc, lin, outputs)
        self._blocks = _modal_blocks_cached(lin)
        self.band = _band(sc) if lin.has_wheels else None
        self.rec = None
        if sc.track in ("ballasted", "slab") and lin.has_wheels:
            w_poly = polygon_inputs(sc)[0]
            self.rec = track_receptance(sc, 1.1 * max(self.band[1] if self.band else 0.0, sc.omega,
                                                      w_poly.max(initial=0.0)))

    def dynamic_stiffness(self, w: float) -> np.ndarray:
        """K' - w^2 M + i w C of the vehicle on the contact springs, (n_d, n, n); with rubber
        hangers plus sum_i Km_i (g_i(w) - 1) P_i (_Rubber)."""
        Z = self.Kp - w**2 * self.M + 1j * w * self.C
        if self.rubber is not None:
            Z = Z + self.rubber.correction(np.full((self.n_d, 1), float(w)))[:, 0]
        return Z

    def _force_gain(self, name: str, k, c, w):
        """The force per elongation of a motor suspension connector: k + i w c, and for a rubber
        hanger k g_i(w) + i w c (k, c (n_d,) or (n_d, 1); w (n_d, m) or a number)."""
        if self.rubber is not None and motor_health.is_hanger_force(name):
            g = self.rubber.gain(name, np.broadcast_to(np.asarray(w, dtype=float), np.shape(k)) if np.ndim(w) == 0
                                 else w)
            return k * g + 1j * w * c
        return k + 1j * w * c

    def _direct_transfer(self, w: np.ndarray, zv: np.ndarray) -> dict:
        """wheel_input_transfer by a direct solve of the dynamic stiffness at each frequency
        (rubber hangers: their stiffness depends on frequency, so the modal sum does not hold)."""
        n_d, kH, W = self.n_d, self.kH, self.lin.wheel
        m = w.shape[1]
        Y = np.empty((n_d, m, len(self.out_names)), dtype=complex)
        P = np.empty((n_d, m, 4), dtype=complex)
        corr_all = self.rubber.correction(w)                           # (n_d, m, n, n)
        for d in range(n_d):
            for a in range(0, m, 512):
                wc = w[d, a:a + 512]
                Z = (self.Kp[d] - wc[:, None, None] ** 2 * self.M + 1j * wc[:, None, None] * self.C[d]
                     + corr_all[d, a:a + 512])
                X = np.linalg.solve(Z, np.broadcast_to(W.T, Z.shape[:1] + W.T.shape))   # (k, n, 4)
                Hp = W @ X
                Rw = (self.rec.at(wc) if self.rec is not None
                      else np.zeros((wc.size, 4, 4), dtype=complex))
                u = np.empty((1, wc.size, 4), dtype=complex)
                Pd = np.empty_like(u)
                _wheel_interface(np.ascontiguousarray(Rw[None]), np.ascontiguousarray(Hp[None]),
                                 np.ascontiguousarray(zv[d, a:a + 512][None]), kH, u, Pd)
                x = kH * (X @ u[0, :, :, None])[..., 0]                 # (k, n)
                y = x @ self.Cout.T
                y[:, self.is_acc] *= -(wc[:, None] ** 2)
                Y[d, a:a + 512] = y
                P[d, a:a + 512] = Pd[0]
        return Y, P

    def names(self) -> list[str]:
        return self.out_names + ([f"wheel{i + 1}_force" for i in range(4)] if self.lin.has_wheels else [])

    def irregularity_transfer(self, w: np.ndarray) -> dict:
        """Response of every output at frequencies w (n_d, m) rad/s to a unit-amplitude profile
        harmonic exp(i w t) under the leading wheel (wheel i sees it delayed by tau_i): the
        pseudo-excitation with sqrt(S_t) = 1. {name: (n_d, m) complex}."""
        x = wheel_offsets(self.sc.params)
        tau = x / self.sc.speed
        if x[0] == 0.0 and x[3] == x[1] + x[2]:
            # wheelsets at 0, a, b, a + b: two phase factors and their product instead of
            # four complex exponentials (a tenth of a batch's time)
            zv = np.empty(np.shape(w) + (4,), dtype=complex)
            zv[..., 0] = 1.0
            zv[..., 1] = np.exp(-1j * tau[1] * w)
            zv[..., 2] = np.exp(-1j * tau[2] * w)
            np.multiply(zv[..., 1], zv[..., 2], out=zv[..., 3])
        else:
            zv = np.exp(-1j * w[..., None] * tau)
        return self.wheel_input_transfer(w, zv)

    def wheel_input_transfer(self, w: np.ndarray, zv: np.ndarray) -> dict:
        """Response of every output at frequencies w (n_d, m) rad/s to the wheel inputs
        zv (n_d, m, 4) exp(i w t) (m). {name: (n_d, m) complex}."""
        n_d, kH, W, lam = self.n_d, self.kH, self.lin.wheel, self.lam
        w = np.ascontiguousarray(np.broadcast_to(w, (n_d,) + np.shape(w)[-1:]), dtype=float)
        rec = self.rec
        if rec is not None:
            rec.check_range(w)
        if self.rubber is not None:
            zv = np.ascontiguousarray(np.broadcast_to(zv, w.shape + (4,)), dtype=complex)
            Y, P = self._direct_transfer(w, zv)
            return self._named(w, Y, P)
        modes, offs, U = self._blocks
        k = int(np.max(np.diff(offs)))
        sel = np.zeros((lam.shape[1], 4, k))                             # each mode's basis columns
        for q in range(len(offs) - 1):
            sel[modes[q]:modes[q + 1], :, :offs[q + 1] - offs[q]] = U[:, offs[q]:offs[q + 1]]
        alpha = np.einsum("rik,dir->drk", sel, W @ self.Vx)               # U^T W v_r
        beta = np.ascontiguousarray(np.einsum("dri,rik->drk", self.L @ W.T, sel))  # l_r W^T U
        AB = np.ascontiguousarray(alpha[..., :, None] * beta[..., None, :])
        CV = np.ascontiguousarray(np.swapaxes(self.Cout @ self.Vx, 1, 2))  # (n_d, 2n, n_out)
        zv = np.ascontiguousarray(np.broadcast_to(zv, w.shape + (4,)), dtype=complex)
        Y = np.empty(w.shape + (len(self.out_names),), dtype=complex)
        P = np.empty_like(zv)                                            # wheel forces
        _modal_transfer(w, np.ascontiguousarray(lam), modes, offs, AB, beta, U, CV, self.is_acc,
                        zv, kH, None if rec is None else rec.rotated(U),
                        0.0 if rec is None else rec.step, 0.0 if rec is None else rec.dt, Y, P)
        return self._named(w, Y, P)

    def _named(self, w, Y, P) -> dict:
        out = {name: Y[:, :, o] for o, name in enumerate(self.out_names)}
        for name, (k, c) in self.force_kc.items():                       # elongation -> force
            out[name] = self._force_gain(name, k[:, None], c[:, None], w) * out[name]
        for i in range(4):
            out[f"wheel{i + 1}_force"] = P[:, :, i]
        return out

    def unbalance_response(self, w_eval: float | None = None) -> dict:
        """Complex amplitude of every output under the rotor unbalance at the rotor speed (the
        dynamics evaluated at ``w_eval`` if given: see paired_rms' warp)."""
        sc, kH, W, n_d = self.sc, self.kH, self.lin.wheel, self.n_d
        f = sc.unbalance_force * self.lin.f_unbalance
        wr = sc.omega if w_eval is None else w_eval
        Gv = np.linalg.inv(self.dynamic_stiffness(wr))
        x0 = Gv @ f
        # the same wheel interface as the random input, driven by kH R W x0: u = z_r, and
        # P = kH (W x - z_r) = kH W x0 + kH (kH H' - I) z_r
        Rw = (self.rec.at(np.full((n_d, 1), wr)) if self.rec is not None
              else np.zeros((n_d, 1, 4, 4), dtype=complex))
        Hp = (W @ Gv @ W.T)[:, None]
        rhs = kH * (Rw @ (W @ x0[..., None])[:, None])[..., 0]          # (n_d, 1, 4)
        zr, P = np.empty_like(rhs), np.empty_like(rhs)
        _wheel_interface(Rw, Hp, rhs, kH, zr, P)
        x = x0 + kH * (Gv @ (W.T @ zr[:, 0, :, None]))[..., 0]
        P = kH * (x0 @ W.T) + P[:, 0]
        out = {name: (self.Cout[o] @ x.T) * (-(wr**2) if self.is_acc[o] else 1.0)
               for o, name in enumerate(self.out_names)}
        for name, (k, c) in self.force_kc.items():
            out[name] = self._force_gain(name, k, c, wr) * out[name]
        if self.lin.has_wheels:
            for i in range(4):
                out[f"wheel{i + 1}_force"] = P[:, i]
        return out

    def polygon_response(self, warp_dt: float | None = None):
        """(w (k,) rad/s, {name: (n_d, k) complex amplitudes}) of the polygon lines; with
        warp_dt the dynamics are evaluated at the trapezoidal rule's warped frequencies."""
        w, a = polygon_inputs(self.sc)
        if not w.size:
            return w, {name: np.zeros((self.n_d, 0), dtype=complex) for name in self.names()}
        w_eval = (2 / warp_dt) * np.tan(w * warp_dt / 2) if warp_dt else w
        W = np.broadcast_to(w_eval, (self.n_d, w.size)).copy()
        return w, self.wheel_input_transfer(W, np.broadcast_to(a, (self.n_d,) + a.shape))

    def spectra(self, quadrature: str = "standard"):
        """(nodes (n_d, m), weights, {name: one-sided PSD (n_d, m) in unit^2/(rad/s)}) on the
        frequency grid of ``quadrature`` (inputs.frequency_grid)."""
        if self.band is None:
            empty = np.zeros((self.n_d, 0))
            return empty, empty, {name: empty for name in self.names()}
        nodes, weights = frequency_grid(*self.band, self.lam, quadrature)
        S_t = input_psd(self.sc, nodes)
        H = self.irregularity_transfer(nodes)
        return nodes, weights, {name: S_t * np.abs(h) ** 2 for name, h in H.items()}


def solve_batch(sc: Scenario, values: np.ndarray, symbols: tuple, lin: LinearVehicle | None = None,
                outputs=None, quadrature: str = "standard", hysteretic: str = "exact"):
    """Variances of all outputs for designs ``values`` (n_d, len(symbols)) of the linear
    suspension symbols on scenario ``sc`` (whose params give every other value). Returns
    (nodes (n_d, m), weights, spectra {name: (n_d, m)}, lines {name: (n_d,)}, receptance,
    (polygon w (k,), {name: (n_d, k)})): lines are the unbalance (plus a polygon line at the
    same frequency, coherently), the last item the other polygon lines. ``hysteretic``: rubber
    hangers' model (LinearSystem)."""
    if sc.track not in ("ballasted", "slab", "rigid"):
        raise ParameterError(f"track must be ballasted, slab or rigid, got {sc.track!r}")
    system = LinearSystem(sc, values, symbols, lin, outputs, hysteretic)
    nodes, weights, spectra = system.spectra(quadrature)
    lines = system.unbalance_response()
    w_poly, poly = system.polygon_response()
    same = np.isclose(w_poly, sc.omega, rtol=1e-9, atol=0.0) if w_poly.size else None
    if same is not None and same.any():
        lines = {k: v + poly[k][:, same].sum(axis=1) for k, v in lines.items()}
        w_poly, poly = w_poly[~same], {k: v[:, ~same] for k, v in poly.items()}
    return nodes, weights, spectra, lines, system.rec, (w_poly, poly)

