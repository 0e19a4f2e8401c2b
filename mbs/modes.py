"""Eigen analysis of the vehicle on the rigid track with the contact linearised at the static load.

Each wheelset stands on a spring of the tangent Hertz stiffness 1.5 P0^(1/3) / G. The damped
problem is solved in state space; every mode is reported with its undamped natural frequency
|lambda| / 2 pi, its damping ratio -Re(lambda) / |lambda|, and a label naming the coordinate
that holds most of its kinetic energy (m_i |phi_i|^2). A real eigenvalue (a supercritically damped
motion, e.g. the frame bounce with Cpz = 30 kN s/m) is flagged ``overdamped``; its "frequency" is
then its decay rate |lambda| / 2 pi, not an oscillation.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from . import contact
from .parameters import Parameters
from .results import coordinate_signal_name
from .vehicle import build_vehicle


def eigen_analysis(params: Parameters | None = None, motor: str = "elastic", tread: str = "worn") -> list[dict]:
    """Modes sorted by natural frequency: dicts with frequency_hz, damped_frequency_hz,
    damping_ratio, label, participation (kinetic-energy share per coordinate, summing to 1)."""
    p = params or Parameters()
    veh = build_vehicle(p, motor)
    K = veh.K.copy()
    if veh.has_wheels:
        kH = contact.linearised_stiffness(p.static_wheel_load, contact.contact_constant(p.R, tread))
        K += kH * veh.wheel.T @ veh.wheel
    n = veh.n
    Minv = np.linalg.inv(veh.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ veh.C]])
    lam, vec = scipy.linalg.eig(A)
    modes = []
    for k in np.argsort(np.abs(lam)):
        l = lam[k]
        if l.imag < -1e-9 * abs(l):
            continue  # keep one of each conjugate pair
        phi = vec[:n, k]
        energy = np.real(np.diag(veh.M)) * np.abs(phi) ** 2
        share = energy / energy.sum()
        dominant = veh.names[int(np.argmax(share))]
        kind = "bounce" if dominant.startswith("z") else "pitch"
        label = coordinate_signal_name(dominant).rsplit("_", 1)[0] + " " + kind
        overdamped = abs(l.imag) <= 1e-9 * abs(l)
        modes.append({
            "overdamped": bool(overdamped),
            "frequency_hz": float(abs(l) / (2 * np.pi)),
            "damped_frequency_hz": float(abs(l.imag) / (2 * np.pi)),
            "damping_ratio": float(-l.real / abs(l)),
            "label": label + (" (overdamped)" if overdamped else ""),
            "participation": {coordinate_signal_name(c): float(s) for c, s in zip(veh.names, share)},
        })
    modes.sort(key=lambda m: m["frequency_hz"])
    return modes
