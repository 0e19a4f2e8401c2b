"""Eigen analysis of the vehicle on the rigid track with the contact linearised at the static load.

Each wheelset stands on a spring of the tangent Hertz stiffness 1.5 P0^(1/3) / G. The damped
problem is solved in state space; every mode is reported with its undamped natural frequency
|lambda| / 2 pi, its damping ratio -Re(lambda) / |lambda|, and a label naming the coordinate
that holds most of its kinetic energy (m_i |phi_i|^2); with a flexible car body
(``carbody_modes`` > 0) a mode led by a bending coordinate is "car body bending k". A real eigenvalue (a supercritically damped
motion, e.g. the frame bounce with Cpz = 30 kN s/m) is flagged ``overdamped``; its "frequency" is
then its decay rate |lambda| / 2 pi, not an oscillation.

The vehicle is fore-aft symmetric (bogie 1 mirrors bogie 2 about the car body centre), so its
modes come in symmetric and antisymmetric families, and a bogie's local mode appears twice, at
frequencies that differ only by the weak coupling through the car body. A solver handed the
whole system returns arbitrary mixtures of such near-equal pairs, whose labels are then
arbitrary too. The eigenproblem is therefore solved on the symmetric and the antisymmetric
subspace separately (the mirror map R commutes with M, C and K), so that every mode is one or
the other (``symmetry``) and each pair gets the two labels that tell its members apart.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from ..physics import contact
from ..physics.parameters import Parameters
from ..physics.scenario import describe_design, well_supported
from ..util.errors import ParameterError
from .results import coordinate_signal_name
from ..physics.vehicle import (MAX_CARBODY_MODES, body_index, body_kind, body_of, build_vehicle,
                               coords, symmetry_basis)


def _label(names, phi, mass, overdamped: bool = False) -> str:
    """What moves in a mode: the dominant kind of body and motion, and, where several bodies of
    that kind take part, which ones and in what phase ("motors bounce (1, 2, 3, 4 in phase)",
    "frames pitch (1, 2 anti-phase)", "motors pitch (1, 3 vs 2, 4)"). An overdamped mode (a
    decay on the dampers between two bodies) also names the other kind of body that holds at
    least a fifth of its kinetic energy ("carbody bounce against frames"), which tells it apart
    from the oscillatory mode of the same body."""
    base = _dominant(names, phi, mass)
    if not overdamped:
        return base
    energy = mass * np.abs(phi) ** 2
    share = {}
    for i, n in enumerate(names):
        share[_family(n)] = share.get(_family(n), 0.0) + energy[i]
    first = _family(names[int(np.argmax(energy))])       # the body family _dominant names
    others = [(e, f) for f, e in share.items() if f != first and e >= 0.2 * sum(share.values())]
    if not others:
        return base
    return f"{base} against {max(others)[1]}s"


def _family(coord: str) -> str:
    """The kind of body a coordinate belongs to: "carbody" (its bending too), "frame", ..."""
    return body_kind(body_of(coord))


# the body of each coordinate's signal name ('frame2_pitch' -> 'frame2'), every coordinate any
# vehicle option has: a table, so that no signal name is taken apart
_SIGNAL_BODY = {coordinate_signal_name(c): body_of(c) for c in coords(MAX_CARBODY_MODES, "separate")}


def _dominant(names, phi, mass) -> str:
    energy = mass * np.abs(phi) ** 2
    k = int(np.argmax(energy))
    if names[k][0] == "q":                                 # a bending coordinate, qc1 ...
        return f"car body bending {names[k][2:]}"
    dof = names[k][0]                                      # 'z' bounce or 'b' pitch
    kind = "bounce" if dof == "z" else "pitch"
    body = body_of(names[k])
    family = _family(names[k])
    ref = phi[k]
    members = []
    for i, n in enumerate(names):
        if n[0] == dof and _family(n) == family and energy[i] >= 0.1 * energy[k]:
            members.append((str(body_index(body_of(n))), float(np.real(phi[i] / ref))))
    if len(members) < 2 or family == "carbody":
        return f"{body} {kind}"
    pos = [m for m, v in members if v > 0]
    neg = [m for m, v in members if v < 0]
    if not neg:
        relation = f"{', '.join(pos)} in phase"
    elif len(pos) == len(neg) == 1:
        relation = f"{pos[0]}, {neg[0]} anti-phase"
    else:
        relation = f"{', '.join(pos)} vs {', '.join(neg)}"
    return f"{family}s {kind} ({relation})"


def _subspaces(veh):
    """[(basis B (n, m) orthonormal, 'symmetric' | 'antisymmetric')] of the fore-aft mirror map,
    or one [(I, None)] if the system is not mirror-symmetric (then the modes are not split)."""
    sym = symmetry_basis(veh.names, veh.M, veh.C, veh.K)
    if sym is None:
        return [(np.eye(veh.n), None)]
    Q, n_plus = sym
    return [(Q[:, :n_plus], "symmetric"), (Q[:, n_plus:], "antisymmetric")]


def _system(params: Parameters | None, motor: str, tread: str, carbody_modes: int = 0,
            motor_rotor: str = "lumped"):
    """The vehicle and its static stiffness on the contact springs; refuses (ParameterError) a
    design that leaves a body unsupported or spans too many orders of magnitude to be solved."""
    p = params or Parameters()
    veh = build_vehicle(p, motor, carbody_modes, motor_rotor)
    K = veh.K.copy()
    if veh.has_wheels:
        kH = contact.linearised_stiffness(p.wheel_load(motor_rotor == "separate"),
                                          contact.contact_constant(p.R, tread))
        K += kH * veh.wheel.T @ veh.wheel
    if not well_supported(K):
        raise ParameterError(f"{describe_design(p)}: the static stiffness is singular (a zero stiffness "
                             "leaves a body unsupported) or its values span too many orders of "
                             "magnitude for an eigen analysis")
    return veh, K


EIGEN_RESIDUAL = 1e-6       # relative residual of an eigenpair accepted (module docstring)


def _check_eigenpairs(lam, vec, M, C, K, p: Parameters) -> None:
    """Refuse eigenpairs that do not solve (lam^2 M + lam C + K) phi = 0 to EIGEN_RESIDUAL
    relative: a design whose masses or stiffnesses are many orders of magnitude apart (Mm = 1e-80
    gives 'modes' of 1e42 Hz) has no modes that mean anything in double precision."""
    m = M.shape[0]
    with np.errstate(all="ignore"):
        phi = vec[:m]
        r = (lam ** 2 * (M @ phi) + lam * (C @ phi) + K @ phi)
        scale = ((np.abs(lam) ** 2 * np.linalg.norm(M, 2) + np.abs(lam) * np.linalg.norm(C, 2)
                  + np.linalg.norm(K, 2)) * np.linalg.norm(phi, axis=0))
        err = np.linalg.norm(r, axis=0) / scale
    if not np.all(err <= EIGEN_RESIDUAL):
        worst = float(np.nanmax(np.where(np.isfinite(err), err, np.inf)))
        raise ParameterError(f"{describe_design(p)}: the eigen analysis is inaccurate (relative residual "
                             f"{worst:.1e}, above {EIGEN_RESIDUAL:g}): values this extreme are "
                             "outside what it resolves")


def eigen_analysis(params: Parameters | None = None, motor: str = "elastic", tread: str = "worn",
                   carbody_modes: int = 0, motor_rotor: str = "lumped") -> list[dict]:
    """Modes sorted by natural frequency: dicts with frequency_hz, damped_frequency_hz,
    damping_ratio, label, participation (kinetic-energy share per coordinate, summing to 1) and
    the mode shape: ``shape`` + i ``shape_imag`` per coordinate (signal names, z in m and pitch in
    rad, z positive down), scaled so that the largest component is 1 (its imaginary part, from
    the damping, is small for lightly damped modes).
    ``carbody_modes``: bending modes of a flexible car body (0: rigid, the paper's);
    ``motor_rotor="separate"``: the rotors as bodies of their own (a mode led by a rotor
    coordinate is labelled "rotor{i} bounce/pitch" or "rotors ...")."""
    veh, K = _system(params, motor, tread, carbody_modes, motor_rotor)
    mass = np.real(np.diag(veh.M))
    modes = []
    for B, symmetry in _subspaces(veh):
        if not B.shape[1]:
            continue
        M, C, Kr = B.T @ veh.M @ B, B.T @ veh.C @ B, B.T @ K @ B
        m = B.shape[1]
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((m, m)), np.eye(m)], [-Minv @ Kr, -Minv @ C]])
        lam, vec = scipy.linalg.eig(A)
        _check_eigenpairs(lam, vec, M, C, Kr, params or Parameters())
        for k in np.argsort(np.abs(lam)):
            l = lam[k]
            if l.imag < -1e-9 * abs(l):
                continue  # keep one of each conjugate pair
            phi = B @ vec[:m, k]
            energy = mass * np.abs(phi) ** 2
            share = energy / energy.sum()
            shape = phi / phi[int(np.argmax(np.abs(phi)))]      # the largest component is 1
            names = [coordinate_signal_name(c) for c in veh.names]
            modes.append({
                **_eigenvalue_entry(l, _label(veh.names, phi, mass, overdamped_mode(l))),
                "symmetry": symmetry,
                "participation": {coordinate_signal_name(c): float(s) for c, s in zip(veh.names, share)},
                "shape": {n: float(v.real) for n, v in zip(names, shape)},
                "shape_imag": {n: float(v.imag) for n, v in zip(names, shape)},
            })
    modes.sort(key=lambda m: m["frequency_hz"])
    return modes


def overdamped_mode(l: complex) -> bool:
    """A real eigenvalue: a decay, no oscillation."""
    return abs(l.imag) <= 1e-9 * abs(l)


def _eigenvalue_entry(l: complex, label: str) -> dict:
    """The frequencies, damping and label of one eigenvalue l (rad/s) of the first-order form."""
    overdamped = overdamped_mode(l)
    return {"overdamped": bool(overdamped),
            "frequency_hz": float(abs(l) / (2 * np.pi)),
            "damped_frequency_hz": float(abs(l.imag) / (2 * np.pi)),
            "damping_ratio": float(-l.real / abs(l)),
            "decay_rate_per_s": float(-l.real),
            "label": label + (" (overdamped)" if overdamped else "")}


def modal_table(params: Parameters | None = None, motor: str = "elastic", tread: str = "worn",
                carbody_modes: int = 0, motor_rotor: str = "lumped") -> dict:
    """The table engineers read (as SIMPACK or UM give it): the undamped eigenfrequencies
    (M, K with the linearised contact), ascending, all of them; the oscillatory damped modes with
    natural frequency |lambda|/2pi, damped frequency Im(lambda)/2pi, damping ratio and label; and
    the overdamped (real) eigenvalues apart, as decay rates (1/s), not frequencies."""
    veh, K = _system(params, motor, tread, carbody_modes, motor_rotor)
    w2 = scipy.linalg.eigh(K, veh.M, eigvals_only=True)
    modes = eigen_analysis(params, motor, tread, carbody_modes, motor_rotor)
    osc = [m for m in modes if not m["overdamped"]]
    return {"motor": motor, "carbody_modes": carbody_modes, "motor_rotor": motor_rotor,
            "undamped_frequencies_hz": [float(np.sqrt(max(v, 0.0)) / (2 * np.pi)) for v in np.sort(w2)],
            "frequencies_hz": [m["frequency_hz"] for m in osc],
            "modes": osc,
            "overdamped": [{"decay_rate_per_s": m["decay_rate_per_s"], "label": m["label"]}
                           for m in modes if m["overdamped"]]}


def pitch_levers(p: Parameters) -> dict:
    """{body family: the half length (m) a pitch is shown at}: the car body at its bogie
    centres (Lc), a frame at its wheelsets (Lt), a motor at its end-beam hanger (L1)."""
    return {"carbody": p.Lc, "frame": p.Lt, "motor": p.L1}


def plot_modes(table: dict, path, n: int = 6, track: str = "rigid",
               params: Parameters | None = None) -> None:
    """Bar charts of the mode shapes (real part, ``shape``) of the first ``n`` oscillatory modes:
    of the vehicle on the rigid track, or standing on ``track`` (its on-track modes, the
    vehicle's part of each shape). Every bar is a displacement in m: a pitch is shown as the
    displacement it gives at its body's lever (``pitch_levers``: the car body at the bogie
    centres), so the bars of one mode compare; the largest is 1."""
    levers = pitch_levers(params or Parameters())
    if track != "rigid":
        table = {"motor": table["motor"],
                 "modes": [m for m in table["on_track"]["modes"] if not m["overdamped"]]}
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    modes = table["modes"][:max(1, n)]
    names = list(modes[0]["shape"])

    def lever(name):
        return levers.get(body_kind(_SIGNAL_BODY[name]), 1.0) if name.endswith("_pitch") else 1.0
    fig, axes = plt.subplots(len(modes), 1, figsize=(max(8.0, 0.42 * len(names)), 1.9 * len(modes)),
                             sharex=True, squeeze=False, constrained_layout=True)
    for m, ax in zip(modes, axes[:, 0]):
        values = np.array([m["shape"][k] * lever(k) for k in names])
        values = values / values[int(np.argmax(np.abs(values)))]
        ax.bar(range(len(names)), values, color=["C3" if v < 0 else "C0" for v in values])
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylim(-1.1, 1.1)
        ax.set_ylabel("shape [m/m]")
        ax.set_title(f"{m['frequency_hz']:.3f} Hz, zeta {m['damping_ratio']:.3f}: {m['label']}"
                     + (f" ({m['symmetry']})" if m.get("symmetry") else ""), fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    symbol = {"carbody": "Lc", "frame": "Lt", "motor": "L1"}       # pitch_levers' symbols
    ticks = [f"{k} x {symbol[body_kind(_SIGNAL_BODY[k])]}"
             if k.endswith("_pitch") else k for k in names]
    axes[-1, 0].set_xticks(range(len(names)), ticks, rotation=60, ha="right", fontsize=8)
    where = "on the rigid track" if track == "rigid" else f"standing on the {track} track"
    fig.suptitle(f"vehicle modes {where}, motor {table['motor']}\ndisplacements, z positive "
                 "down; a pitch at its lever (car body x Lc, frame x Lt, motor x L1); largest 1",
                 fontsize=10)
    from ..util.fileio import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


VEHICLE_SHARE_MIN = 0.3   # modes on a track: kept when the vehicle holds this much kinetic energy


def on_track_modes(params: Parameters | None = None, motor: str = "elastic", tread: str = "worn",
                   carbody_modes: int = 0, track: str = "slab", slab_base: str = "rigid",
                   motor_rotor: str = "lumped") -> list[dict]:
    """Modes of the vehicle standing on a track window (``"ballasted"`` or ``"slab"``) at rest.

    The wheels stand where a run starts (``mbs.physics.scenario.wheel_schedule``), each on the Hertz spring
    linearised at P0 between its wheelset and the rail under it; the window's M, C, K as the
    engines integrate them. The coupled problem (vehicle + window, hundreds of unknowns) is solved
    whole in state space (the window is not fore-aft symmetric about the vehicle, so there is no
    mirror split) and the modes in which the vehicle holds at least VEHICLE_SHARE_MIN of the
    kinetic energy are returned, labelled from the vehicle's part as in ``eigen_analysis``, with
    ``track_share`` the window's share. What the track adds to the rigid-track table: the
    wheelsets bouncing on the track (the P2 resonance) and the damping the track lends them.
    """
    from ..util.errors import ParameterError
    from ..physics.scenario import Scenario, build
    if motor == "isolated":
        raise ParameterError("modes on a track need the vehicle on its wheels (motor 'isolated' has none)")
    sc = Scenario(params=params or Parameters(), motor=motor, tread=tread, track=track,
                  slab_base=slab_base, duration=0.01, speed_kmh=0.0,
                  carbody="flexible" if carbody_modes else "rigid", carbody_modes=carbody_modes or 2,
                  motor_rotor=motor_rotor)
    model = build(sc)
    veh, trk = model.vehicle, model.track
    nv, nt = veh.n, trk.n
    n = nv + nt
    M, C, K = (np.zeros((n, n)) for _ in range(3))
    for A, a, b in ((M, veh.M, trk.M), (C, veh.C, trk.C), (K, veh.K, trk.K)):
        A[:nv, :nv], A[nv:, nv:] = a, b
    W = np.zeros((4, n))
    W[:, :nv] = veh.wheel
    W[:, nv:nv + trk.NM] = -model.rail_modes(0)               # compression w_v - z_rail
    K += contact.linearised_stiffness(model.P0, model.G) * W.T @ W
    Minv = np.linalg.inv(M)
    from ..util.blas import single_thread
    with single_thread():              # a dense 2n x 2n eigenproblem: threads only contend
        lam, vec = scipy.linalg.eig(np.block([[np.zeros((n, n)), np.eye(n)],
                                              [-Minv @ K, -Minv @ C]]))
    mass = np.real(np.diag(M))
    modes = []
    for k in np.argsort(np.abs(lam)):
        l = lam[k]
        if l.imag < -1e-9 * abs(l):
            continue
        phi = vec[:n, k]
        energy = mass * np.abs(phi) ** 2
        share_v = energy[:nv].sum() / energy.sum()
        if share_v < VEHICLE_SHARE_MIN:
            continue
        shape = phi[:nv] / phi[:nv][int(np.argmax(np.abs(phi[:nv])))]
        modes.append({
            **_eigenvalue_entry(l, _label(veh.names, phi[:nv], mass[:nv], overdamped_mode(l))),
            "track_share": float(1.0 - share_v),
            "shape": {coordinate_signal_name(c): float(v.real) for c, v in zip(veh.names, shape)},
        })
    modes.sort(key=lambda m: m["frequency_hz"])
    return modes
