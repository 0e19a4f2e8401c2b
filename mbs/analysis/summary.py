"""The summary table of a run (``mbs simulate``): one layout for every engine.

Rows are labelled in words with the unit in brackets; the columns are the statistics each engine
gives (a time-domain run: RMS, std, max, min; the spectral engine: expected RMS and std only,
"-" where a statistic is not defined). The numbers come from the result's ``metrics()``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import outputs
from ..physics.parameters import Parameters
from ..physics.vehicle import CARBODY_POINTS

_POINT_LABEL = {"carbody": "centre", "carbody_bogie1": "bogie1", "carbody_bogie2": "bogie2"}


def setting(inputs: dict) -> str:
    """The run's setting in words: track, irregularity and motor option (or the isolated motors)."""
    from ..excitation.defects import describe
    i = inputs
    if i["motor"] == "isolated":
        text = "motors isolated on fixed supports (no track, irregularity or wheel loads)"
    else:
        text = f"{i['track']} track, {i['irregularity']}, motor {i['motor']}"
    if i.get("carbody") == "flexible":
        text += f", flexible car body ({i['carbody_modes']} bending modes)"
    if i.get("motor_rotor") == "separate":
        text += ", separate rotors on their bearings"
    if i["motor"] != "isolated" and describe(i):
        text += f", {describe(i)}"
    return text


def header(engine: str, inputs: dict, wall_s: float, time_step: bool = True, note: str = "") -> str:
    """First line: engine, speed, duration (and time step), setting, wall time of build and solve."""
    i = inputs
    dur = f", {i['duration']} s" if i.get("duration") is not None else ""
    dt = f", dt {i['dt']} s" if time_step else ""
    # an Exudyn run off its default path says which (its contact items, Newton, kinematics)
    path = [f"{i[k]} {what}" for k, default, what in (("contact", "object", "contact"),
                                                     ("newton", "accelerated", "Newton path"),
                                                     ("kinematics", "exact", "kinematics"))
            if i.get(k, default) != default]
    engine = f"{engine} ({', '.join(path)})" if path else engine
    return (f"engine {engine}: {i['speed_kmh']} km/h{dur}{dt}, {setting(i)}; "
            f"wall {wall_s:.2f} s (model build and solve){note}")


def _fmt(v, spec="12.4g") -> str:
    width = int(spec.split(".")[0])
    return f"{v:{spec}}" if v is not None else f"{'-':>{width}}"


def _table(title: str, columns, rows) -> list[str]:
    out = [f"{title:<36}" + "".join(f"{c:>12}" for c in columns)]
    for label, values in rows:
        out.append(f"{'  ' + label:<36}" + "".join(_fmt(v) for v in values))
    return out


@dataclass(frozen=True)
class Row:
    """A row of the summary: ``keys`` are metric keys, one per column, or one template with
    ``{c}`` for the section's column values (``a|b``: the first key the result has); values are converted from the catalogue's SI unit
    to ``unit`` (shown in brackets unless the section's title has it). ``repeat``: one row per
    index ``{i}`` (1-4) or ``{j}`` (1-2) in the label and keys. ``when``: a condition of the run
    (_CONDITIONS); ``hide_empty``: left out when every value is None; ``times_g0``: the value
    times the air gap g0 (a ratio shown as a displacement, SI unit m)."""
    label: str
    unit: str
    keys: tuple
    repeat: str = ""
    when: str = "always"
    hide_empty: bool = False
    times_g0: bool = False


@dataclass(frozen=True)
class Section:
    title: str
    columns: tuple              # column headings
    values: tuple = ()          # what ``{c}`` stands for in each column (column-indexed rows)
    rows: tuple = ()
    when: str = "always"
    unit_in_title: bool = False
    hide_empty: bool = False    # left out when none of its rows has a value
    footer: Callable | None = None    # footer(metrics) -> a line below the section


_MOTORS, _WHEELS = tuple(range(1, 5)), tuple(range(1, 5))
_TAGS = (("km1", "Km1 hanger"), ("km2", "Km2 hanger"))


def _motor_health_rows() -> tuple:
    rows = [Row("rotor vertical acc RMS", "m/s2", ("rotor{c}_z_acc_rms",), when="rotor"),
            Row("eccentricity/g0 max, g0 {g0_mm:g} mm", "-", ("motor{c}_eccentricity_ratio_max",),
                when="rotor"),
            Row("air gap min", "mm", ("motor{c}_air_gap_min",), when="rotor")]
    for tag in ("outer", "inner"):
        rows += [Row(f"bearing {tag} force RMS", "N", (f"motor{{c}}_bearing_{tag}_force_rms|motor{{c}}_bearing_{tag}_force_std",),
                     when="rotor"),
                 Row(f"bearing {tag} DEL m=5", "N", (f"motor{{c}}_bearing_{tag}_force_del",),
                     when="rotor", hide_empty=True),
                 Row(f"bearing {tag} P_eq ISO 281", "N",
                     (f"motor{{c}}_bearing_{tag}_equivalent_load",), when="rotor")]
    rows += [Row("coupling force RMS", "N", ("motor{c}_coupling_force_rms|motor{c}_coupling_force_std",), when="rotor"),
             Row("magnetic pull RMS", "N", ("motor{c}_ump_force_rms|motor{c}_ump_force_std",), when="rotor"),
             # the default g0 is a placeholder (the paper gives none): the displacement itself
             Row("|zm-zw|/g0 max, g0 {g0_mm:g} mm", "-", ("motor{c}_air_gap_ratio_max",),
                 when="g0_given", hide_empty=True),
             Row("|zm-zw| max", "mm", ("motor{c}_air_gap_ratio_max",), when="g0_placeholder",
                 hide_empty=True, times_g0=True)]
    # with a separate rotor the paper's bearing Kmb is gone: its bearings have the rows above
    for tag, label in _TAGS + (("bearing", "bearing"),):
        when = "no_rotor" if tag == "bearing" else "always"
        rows += [Row(f"{label} force std", "N", (f"motor{{c}}_{tag}_force_std",), when=when),
                 Row(f"{label} force max |.|", "N", (f"motor{{c}}_{tag}_force_max",), when=when,
                     hide_empty=True)]
    for tag, label in _TAGS:                  # fatigue (mbs.analysis.fatigue) and travel
        rows += [Row(f"{label} DEL m=5", "N", (f"motor{{c}}_{tag}_force_del",), hide_empty=True),
                 Row(f"{label} DEL m=3", "N", (f"motor{{c}}_{tag}_force_del_m3",), hide_empty=True),
                 Row(f"{label} travel RMS", "mm", (f"motor{{c}}_{tag}_travel_rms",),
                     hide_empty=True)]
    return tuple(rows)


def _static_load_line(m: dict) -> str:
    loss = m.get("contact_loss_steps")
    return (f"  static wheel load P0 = {m['static_wheel_load'] / 1e3:.2f} kN"
            + (f", steps with contact loss: {loss}" if loss is not None else ""))


SECTIONS = (
    Section("quantity", ("RMS", "max |.|"), rows=(
        Row("motor{i} vertical acc", "m/s2", ("motor{i}_z_acc_rms", "motor{i}_z_acc_max"), "i"),
        Row("motor{i} pitch acc", "rad/s2", ("motor{i}_pitch_acc_rms", "motor{i}_pitch_acc_max"), "i"),
        Row("motor{i} clearance zm-zw", "mm", ("motor{i}_clearance_rms", None), "i"),
        Row("car body vertical acc", "m/s2", ("carbody_z_acc_rms", "carbody_z_acc_max"),
            when="vehicle"),
        Row("car body pitch acc", "rad/s2", ("carbody_pitch_acc_rms", None), when="vehicle"),
        Row("frame{j} vertical acc", "m/s2", ("frame{j}_z_acc_rms", None), "j", when="vehicle"),
        Row("frame{j} pitch acc", "rad/s2", ("frame{j}_pitch_acc_rms", None), "j", when="vehicle"))),
    Section("wheel-rail force [kN]", ("std", "min", "max"), when="wheels", unit_in_title=True,
            footer=_static_load_line,
            rows=(Row("wheel{i}", "kN", ("wheel{i}_force_std", "wheel{i}_force_min",
                                         "wheel{i}_force_max"), "i"),)),
    Section("ride comfort (vertical)", ("centre", "bogie1", "bogie2"), CARBODY_POINTS,
            when="wheels", rows=(
                Row("acc RMS", "m/s2", ("{c}_z_acc_rms",)),
                Row("acc max |.|", "m/s2", ("{c}_z_acc_max",)),
                Row("Sperling W_z", "-", ("{c}_sperling_z",)),
                Row("ISO 2631 a_w,z", "m/s2", ("{c}_iso2631_z",)))),
    Section("running safety", tuple(f"wheel{i}" for i in _WHEELS), _WHEELS, when="wheels",
            hide_empty=True, rows=(
        Row("unloading (P0-P)/P0 max", "-", ("wheel{c}_unloading_max",), hide_empty=True),
        # the spectral engine's Gaussian estimate
        Row("contact-loss probability", "-", ("wheel{c}_contact_loss_probability",),
            hide_empty=True))),
    Section("motor health", tuple(f"motor{i}" for i in _MOTORS), _MOTORS, rows=_motor_health_rows()),
)


def _conditions(m: dict, inputs: dict, params: Parameters) -> dict:
    vehicle = inputs["motor"] != "isolated"     # car body and frames at rest: no rows
    rotor = m.get("motor1_eccentricity_ratio_max") is not None or m.get("rotor1_z_acc_rms") is not None
    placeholder = not params.given("g0")    # a gap the user set, whatever its value: the ratio means something
    return {"always": True, "vehicle": vehicle, "wheels": vehicle and m.get("wheel1_force_std") is not None,
            "rotor": rotor, "no_rotor": not rotor, "g0_given": not rotor and not placeholder,
            "g0_placeholder": not rotor and placeholder}


def _row_values(row: Row, section: Section, m: dict, params: Parameters, index: int | None):
    keys = ([row.keys[0].replace("{c}", str(c)) for c in section.values]
            if section.values else list(row.keys))
    if index is not None:
        keys = [k if k is None else k.replace(f"{{{row.repeat}}}", str(index)) for k in keys]
    values = []
    for key in keys:
        # "a|b": the first of the keys a result has (a zero-mean force: its RMS in the time
        # domain, its standard deviation, the same number, from the spectral engine)
        key = None if key is None else next((k for k in key.split("|") if m.get(k) is not None),
                                            None)
        v = None if key is None else m.get(key)
        if v is not None:
            si = "m" if row.times_g0 else (outputs.unit_of(key) or "-")
            v = (v * params.g0 if row.times_g0 else v) / outputs.factor(si, row.unit)
        values.append(v)
    return values


def _groups(rows) -> list:
    """Consecutive rows with the same ``repeat`` as one group: a repeated group is printed
    index by index (motor1's rows, then motor2's ...)."""
    groups = []
    for row in rows:
        if groups and groups[-1][0] == row.repeat:
            groups[-1][1].append(row)
        else:
            groups.append((row.repeat, [row]))
    return groups


def _section_rows(section: Section, m: dict, params: Parameters, cond: dict) -> list:
    out = []
    unit = (lambda row: "") if section.unit_in_title else (lambda row: f" [{row.unit}]")
    for repeat, rows in _groups(r for r in section.rows + _registered_rows(section) if cond[r.when]):
        for index in {"i": _MOTORS, "j": (1, 2)}.get(repeat, (None,)):
            for row in rows:
                values = _row_values(row, section, m, params, index)
                if row.hide_empty and all(v is None for v in values):
                    continue
                label = row.label.format(i=index, j=index, g0_mm=params.g0 * 1e3)
                out.append((label + unit(row), values))
    return out


def _registered_rows(section: Section) -> tuple:
    """Rows of metrics added through the catalogue (outputs.register_metric(summary=...))."""
    out = []
    for metric in outputs.registered_metrics():
        if metric.summary is None or metric.summary[0] != section.title:
            continue
        label, unit = metric.summary[1], metric.summary[2]
        key = metric.pattern.replace("{i}", "{c}") if section.values else metric.pattern
        keys = (key,) if section.values else (key,) + (None,) * (len(section.columns) - 1)
        out.append(Row(label, unit, keys, hide_empty=True))
    return tuple(out)


def table(m: dict, inputs: dict, params: Parameters) -> list[str]:
    """The body of the summary from a metrics dict (keys of Result.metrics / SpectralResult.metrics),
    laid out by SECTIONS with the units of the output catalogue (mbs.analysis.outputs)."""
    cond = _conditions(m, inputs, params)
    out = []
    for section in SECTIONS:
        if not cond[section.when]:
            continue
        rows = _section_rows(section, m, params, cond)
        if rows or not section.hide_empty:
            out += _table(section.title, section.columns, rows)
        if section.footer is not None:
            out.append(section.footer(m))
    if cond["rotor"] and m.get("rotor_steady_state_from") is not None:
        out.append(f"  (rotor maxima, air gap, bearing P_eq and rub/stability checks from t = "
                   f"{m['rotor_steady_state_from']:.3g} s: the rotors' start-up transient excluded; "
                   "RMS from the discard; magnetic stability limit e/g0 = "
                   f"{m['rotor_critical_eccentricity_ratio']:.3f}; docs/motor-rotor.md)")
    if cond["g0_placeholder"] and m.get("motor1_air_gap_ratio_max") is not None:
        out.append("  (air-gap ratio |zm-zw|/g0: set the motor's air gap, --set g0=..., to have it "
                   "printed; docs/indices.md)")
    return out

