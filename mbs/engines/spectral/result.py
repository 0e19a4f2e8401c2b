"""SpectralResult: the variances of the linearised model's outputs, their metrics and summary
(plots: mbs.analysis.plots)."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from ...analysis import comfort, fatigue, motor_health, outputs
from ...util.errors import ParameterError
from ...physics.vehicle import CARBODY_POINTS


def force_dels(omega, weights, S, lines=()) -> dict:
    """{key suffix ('_del', '_del_m3'): expected DEL (N, 1 cycle per second)} of a force from its
    one-sided PSD S (unit^2/(rad/s)) on quadrature nodes omega (rad/s) with weights (rad/s), by
    Dirlik's method with the harmonic lines ``lines`` ((omega rad/s, complex amplitude), ...:
    the unbalance, the polygons) as one equivalent sine (mbs.analysis.fatigue.dirlik_del_rate). Arrays
    over designs broadcast ((n_d, m) nodes, (n_d,) amplitudes)."""
    f = np.asarray(omega) / (2 * np.pi)
    wS = weights * S                     # S(w) dw = G(f) df
    mom = [np.sum(wS * f ** k, axis=-1) for k in (0, 1, 2, 4)]
    a, f_sine = fatigue.equivalent_sine([(np.asarray(w) / (2 * np.pi), amp) for w, amp in lines])
    rates = fatigue.dirlik_del_rates(*mom, tuple(motor_health.DEL_SUFFIX), a, f_sine)
    return dict(zip(motor_health.DEL_SUFFIX.values(), rates))


@dataclass
class SpectralResult:
    """Variances of the linearised model's outputs: a random part (PSD over the quadrature nodes)
    and the unbalance harmonic. Metrics are RMS values (SI); wheel forces as standard
    deviations about the static load."""
    inputs: dict
    omega: np.ndarray               # (m,) rad/s, quadrature nodes (sorted)
    weights: np.ndarray             # (m,) rad/s
    spectra: dict                   # name -> (m,) one-sided PSD, unit^2 / (rad/s)
    lines: dict                     # name -> complex amplitude at the rotor speed
    static_wheel_load: float | None
    wall_time_s: float = math.nan
    engine: str = "spectral"
    receptance_tail: float | None = None
    record_length: float | None = None     # s, the record the Sperling index is the expectation for
    harmonic_omega: np.ndarray = field(default_factory=lambda: np.zeros(0))   # rad/s, polygons
    harmonics: dict = field(default_factory=dict)   # name -> (k,) complex amplitudes there
    warnings: list = field(default_factory=list)    # the model used outside its validity, in words

    def variance(self, name: str) -> float:
        h = self.harmonics.get(name)
        lines = 0.0 if h is None or not len(h) else float(np.vdot(h, h).real)
        return float(np.dot(self.weights, self.spectra[name]) + 0.5 * abs(self.lines[name]) ** 2
                     + 0.5 * lines)

    def metrics(self) -> dict:
        m = {}
        for name in self.spectra:
            m[outputs.spectral_key(name)] = math.sqrt(self.variance(name))
        # the hangers' and the rotor bearings' DELs (outputs.has_dels) in one vectorised call
        del_forces = [name for name in self.spectra if outputs.has_dels(name, outputs.SPECTRAL)]
        if del_forces:
            for suffix, v in self.force_dels(del_forces).items():
                m.update({name + suffix: float(x) for name, x in zip(del_forces, v)})
        if any(motor_health.is_hanger_force(name) for name in self.spectra):
            from types import SimpleNamespace     # the values only: no Parameters validation
            m.update({k: float(v) for k, v in
                      motor_health.static_sag(SimpleNamespace(**self.inputs["params"]),
                                              separate_rotor=self.inputs.get("motor_rotor") == "separate").items()})
        m.update(self.comfort_metrics())
        m["static_wheel_load"] = self.static_wheel_load
        if self.static_wheel_load is not None:      # Phi(-P0/sigma), see api.contact_loss_probability
            for i in range(1, 5):
                sigma = m.get(f"wheel{i}_force_std")
                if sigma is not None:
                    m[f"wheel{i}_contact_loss_probability"] = (
                        0.5 * math.erfc(self.static_wheel_load / (sigma * math.sqrt(2.0)))
                        if sigma > 0 else 0.0)
        m.update(outputs.extra_metrics(self, outputs.SPECTRAL))
        return m

    def force_dels(self, names) -> dict:
        """{'_del': DEL at m = 5, '_del_m3': at m = 3} (N, 1 cycle per second, Dirlik), each an
        array over the forces ``names``."""
        S = np.array([self.spectra[n] for n in names])
        lines = [(self.inputs["rotor_speed"], np.array([self.lines[n] for n in names]))]
        lines += [(w, np.array([self.harmonics[n][k] for n in names]))
                  for k, w in enumerate(self.harmonic_omega)]
        return force_dels(self.omega, self.weights, S, lines)

    def comfort_metrics(self) -> dict:
        """ISO 2631-1 Wk weighted RMS (|Wk|^2 times the PSD, integrated, plus the harmonic lines)
        and the expected Sperling index of a record of ``record_length`` s (mbs.analysis.comfort), at the
        car body centre and the floor points above the bogies."""
        m = {}
        f = self.omega / (2 * np.pi)
        wf = self.weights / (2 * np.pi)
        fr = self.inputs["rotor_speed"] / (2 * np.pi)
        wk2, F = comfort.wk_magnitude(f) ** 2, comfort.sperling_correction(f)   # once, 3 points
        for point in CARBODY_POINTS:
            name = f"{point}_z_acc"
            S = 2 * np.pi * self.spectra[name]
            line = ((fr, self.lines[name]),) + tuple(       # the rotor unbalance and the polygons
                zip(self.harmonic_omega / (2 * np.pi), self.harmonics.get(name, ())))
            m[f"{point}_iso2631_z"] = comfort.iso2631_weighted_rms_spectral(f, wf, S, line, wk2)
            m[f"{point}_sperling_z"] = (None if self.record_length is None else
                                        comfort.sperling_spectral(f, wf, S, self.record_length, line, F))
        return m

    def psd(self, name: str):
        """(f in Hz, one-sided PSD in unit^2/Hz) of the random part; the unbalance is a line
        (``lines[name]``, complex amplitude), not part of the density."""
        if name not in self.spectra:
            raise ParameterError(f"unknown output {name!r}; known: {', '.join(self.spectra)}")
        return self.omega / (2 * np.pi), 2 * np.pi * self.spectra[name]

    def to_dict(self) -> dict:
        metrics = self.metrics()
        return {"engine": self.engine, "inputs": self.inputs, "metrics": metrics,
                "units": outputs.units(metrics),
                "wall_time_s": self.wall_time_s, "warnings": list(self.warnings),
                "outside_validity": bool(self.warnings),
                "note": "spectral engine: expected RMS of the linearised model; maxima are not "
                        "defined and left out"}

    def to_json(self, path) -> None:
        from ...util.fileio import atomic_write
        from ...analysis.results import _json_default
        text = json.dumps(self.to_dict(), indent=2, default=_json_default)
        with atomic_write(path, "w") as f:
            f.write(text)

    def summary(self) -> str:
        """The table every engine prints (mbs.analysis.summary), with the spectral engine's statistics."""
        from ...analysis import summary
        from ...physics.parameters import Parameters
        i = self.inputs
        lines = [summary.header("spectral", i, self.wall_time_s, time_step=False,
                                note="; expected values of the linearised model, no maxima"),
                 *([i["profile_summary"]] if i.get("profile_summary") else [])]
        lines += summary.table(self.metrics(), i, Parameters.from_record(i["params"], i.get("params_placeholders", ())))
        if i["motor"] != "isolated":
            lines.append(f"  (Sperling: expected index of a {self.record_length:g} s record, "
                         "docs/indices.md)")
        return "\n".join(lines)

    def plot(self, path, motor: int = 1) -> None:
        """PSDs of motor ``motor``, the car body and the wheel force (mbs.analysis.plots)."""
        from ...analysis.plots import plot_spectral
        plot_spectral(self, path, motor)
