"""Parameter files and presets: read a vehicle/track from TOML or JSON, list and export them.

A parameter file (TOML or JSON) has the parameter symbols as top-level keys, each a number in
the unit ``mbs params`` lists, or a table ``{ value = ..., unit = "..." }``; if any key of a file
gives a unit, every key must (a file that declares units is checked throughout). A unit may be
the model's or another of the same quantity (UNIT_FACTORS: t, mm, kN/m, MN/m, kN s/m, MPa, ...),
as measured profiles take mm and records g: the value is converted and the run's notes say so;
a unit of another quantity is refused. Optional
top-level keys:

* ``convention``: ``"per-rail"`` (the model's own values, the default) or ``"full-vehicle"``:
  whole-body masses and inertias (car body, bogie frame, wheelset) and the car body bending
  stiffness are then halved to the model's per-rail values; suspension stiffness and damping are
  read per side (one axle box, one bogie side: what vehicle data sheets give) and motor and track
  values as the model's, so they are not converted.
* ``meta``: a table of free-form notes (source, vehicle, date), kept in the run's record.

The JSON a run writes (``simulate --json``) is accepted as is: its ``inputs.params`` block is
read (the whole file or that block alone). Files are applied in order over a preset (default
``paper-2020``, Table 1 of the reference paper); ``--set`` applies last.

Presets are TOML files shipped in ``mbs/physics/presets/``, each citing its source.
"""
from __future__ import annotations

import difflib
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from ..util.errors import ParameterError
from .parameters import FULL_VEHICLE_FACTOR, Parameters, _check, _coerce, is_flag

PRESETS_DIR = Path(__file__).parent / "presets"
DEFAULT_PRESET = "paper-2020"
CONVENTIONS = ("per-rail", "full-vehicle")
# mass -> its pitch inertia: changing one without the other changes the radius of gyration
INERTIA_OF = {"Mc": "Jc", "Mt": "Jt", "Mm": "Jm"}


def preset_names() -> list[str]:
    return sorted(p.stem for p in PRESETS_DIR.glob("*.toml"))


def preset_path(name: str) -> Path:
    names = preset_names()
    if name not in names:
        raise ParameterError(f"--preset: unknown preset {name!r}; presets: {', '.join(names)}")
    return PRESETS_DIR / f"{name}.toml"


@dataclass
class ParamFile:
    """One file's values, in the model's (per-rail) convention."""
    path: str
    values: dict
    convention: str = "per-rail"
    meta: dict = field(default_factory=dict)
    converted: dict = field(default_factory=dict)    # symbol -> (file value, model value)
    units: dict = field(default_factory=dict)        # symbol -> (value, unit) as the file gives it


# the other units a file may give a value in, by the model's unit (normalised): the factor to it;
# a unit of another quantity is refused ("convert the value")
UNIT_FACTORS = {
    "kg": {"t": 1e3, "g": 1e-3},
    "m": {"mm": 1e-3, "cm": 1e-2, "km": 1e3},
    "N/m": {"kN/m": 1e3, "MN/m": 1e6, "N/mm": 1e3, "kN/mm": 1e6},
    "Ns/m": {"kNs/m": 1e3, "Ns/mm": 1e3},
    "kgm2": {"tm2": 1e3},
    "kg/m": {"t/m": 1e3},
    "Pa": {"kPa": 1e3, "MPa": 1e6, "GPa": 1e9, "N/mm2": 1e6},
    "N/m2": {"kN/m2": 1e3, "MN/m2": 1e6, "N/mm2": 1e6},
    "Nm2": {"kNm2": 1e3, "MNm2": 1e6},
    "m4": {"cm4": 1e-8, "mm4": 1e-12},
}


def unit_factor(symbol: str, unit: str) -> float | None:
    """Factor from ``unit`` to ``symbol``'s unit (1 for that unit itself), or None."""
    own = _norm_unit(Parameters.unit(symbol))
    given = _norm_unit(unit)
    if given == own:
        return 1.0
    return UNIT_FACTORS.get(own, {}).get(given)


def _norm_unit(u: str) -> str:
    u = str(u).replace("*", " ").replace("·", " ").replace("^", "").replace("²", "2").replace("⁴", "4")
    return "".join(u.split())


def _no_repeated_keys(pairs) -> dict:
    """A JSON object whose keys are distinct (TOML refuses a repeated key; JSON would keep the
    last one silently)."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"the key {k!r} is given twice")
        out[k] = v
    return out


def _raw(path: Path) -> dict:
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ParameterError(f"--params: {str(path)!r} must end in .toml or .json")
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise ParameterError(f"--params: cannot read {str(path)!r}: {exc.strerror or exc}") from None
    try:
        if suffix == ".toml":
            import tomllib
            data = tomllib.loads(text.decode("utf-8"))
        else:
            data = json.loads(text, object_pairs_hook=_no_repeated_keys)
    except (ValueError, UnicodeDecodeError) as exc:     # TOMLDecodeError, JSONDecodeError
        raise ParameterError(f"--params: {str(path)!r} is not valid {suffix[1:].upper()}: {exc}") from None
    except RecursionError:
        raise ParameterError(f"--params: {str(path)!r} is nested too deeply to be a parameter "
                             "file") from None
    if not isinstance(data, dict):
        raise ParameterError(f"--params: {str(path)!r} must hold a table of parameter symbols")
    # a run's own JSON record: the whole file, or its "inputs" block
    # (the placeholder defaults it lists, params_placeholders, are not read: they stay placeholders)
    inputs = data["inputs"] if isinstance(data.get("inputs"), dict) else data
    if isinstance(inputs.get("params"), dict) and (inputs is not data or "speed_kmh" in data):
        skip = inputs.get("params_placeholders") or ()
        skip = skip if isinstance(skip, list) else ()
        return {"params": {k: v for k, v in inputs["params"].items() if k not in skip},
                "meta": {"from": "inputs.params of a run record"}}
    if set(data) == {"params"} and isinstance(data["params"], dict):
        return {"params": data["params"], "meta": {}}
    params = {k: v for k, v in data.items() if k not in ("convention", "meta")}
    return {"params": params, "meta": data.get("meta", {}), "convention": data.get("convention", "per-rail")}


def read_file(path) -> ParamFile:
    """Read and check one parameter file (module docstring); values in the model's convention."""
    from ..util.fileio import check_input
    path = Path(path)
    name = str(path)
    check_input(path, "--params")      # a FIFO would block the reader forever
    raw = _raw(path)
    conv = raw.get("convention", "per-rail")
    if conv not in CONVENTIONS:
        raise ParameterError(f"{name}: convention must be one of {CONVENTIONS}, got {conv!r}")
    meta = raw.get("meta", {})
    if not isinstance(meta, dict):
        raise ParameterError(f"{name}: meta must be a table of notes, got {meta!r}")
    known = Parameters.symbols()
    entries = raw["params"]
    with_unit = [k for k, v in entries.items() if isinstance(v, dict) and "unit" in v]
    values, converted, units_given = {}, {}, {}
    for key, item in entries.items():
        scale = 1.0
        if key not in known:
            close = difflib.get_close_matches(key, known, n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise ParameterError(f"{name}: unknown parameter {key!r}{hint}; `mbs params` lists "
                                 "the symbols")
        unit = Parameters.unit(key)
        if isinstance(item, dict):
            extra = set(item) - {"value", "unit"}
            if "value" not in item or extra:
                raise ParameterError(f"{name}: {key} must be a number or {{ value = ..., unit = "
                                     f"\"{unit}\" }}, got {item!r}")
            factor = unit_factor(key, item["unit"]) if "unit" in item else 1.0
            if factor is None:
                others = ", ".join(UNIT_FACTORS.get(_norm_unit(unit), {}))
                raise ParameterError(f"{name}: {key} is in {unit}{f' (or {others})' if others else ''}, "
                                     f"the file says {item['unit']!r} (convert the value)")
            if with_unit and "unit" not in item:
                raise ParameterError(f"{name}: {key} has no unit while the file declares units "
                                     f"for {', '.join(with_unit[:3])}...; give unit = \"{unit}\"")
            if factor != 1.0:
                units_given[key] = (item["value"], item["unit"])
            scale = factor
            item = item["value"]
        elif with_unit:
            raise ParameterError(f"{name}: {key} has no unit while the file declares units for "
                                 f"{', '.join(with_unit[:3])}...; write {key} = {{ value = {item!r}, "
                                 f"unit = \"{unit}\" }}")
        if is_flag(key):
            if not isinstance(item, bool):
                raise ParameterError(f"{name}: {key} must be true or false, got {item!r}")
            values[key] = item
            continue
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ParameterError(f"{name}: {key} must be a number in {unit}, got {item!r}")
        try:
            value = float(item) * scale
        except OverflowError:            # an integer of hundreds of digits
            raise ParameterError(f"{name}: {key} = {str(item)[:20]}... is too large for a number "
                                 f"in {unit}") from None
        try:
            _check(key, value, Parameters.__dataclass_fields__[key].metadata)
        except ParameterError as exc:
            raise ParameterError(f"{name}: {exc}") from None
        if conv == "full-vehicle":
            factor = FULL_VEHICLE_FACTOR.get(Parameters.convention(key), 1.0)
            if factor != 1.0:
                converted[key] = (value, value * factor)
                value *= factor
        values[key] = value
    return ParamFile(name, values, conv, dict(meta), converted, units_given)


@dataclass
class Loaded:
    """The parameters of a run and how they came about (notes for the summary and the record):
    ``sources`` gives, for each symbol, where its value came from: the default's own source,
    the preset or file that set it, or --set."""
    params: Parameters
    notes: list
    warnings: list
    sources: dict = field(default_factory=dict)
    mount: dict | None = None     # the --mount's record (mbs.physics.mounts.apply), if any

    def record(self) -> dict:
        defaults = default_sources()
        return {"notes": list(self.notes), "warnings": list(self.warnings),
                "sources": {k: v for k, v in self.sources.items() if v != defaults.get(k)}}


def default_sources() -> dict:
    """{symbol: the source of its default value}."""
    return {row["symbol"]: row["source"] for row in Parameters.info()}


def _layer_source(where: str, pf: ParamFile) -> str:
    cited = pf.meta.get("source") if isinstance(pf.meta, dict) else None
    return f"{where} ({cited})" if cited else where


def _layer_warnings(before: dict, layer: dict, where: str) -> list[str]:
    out = []
    for m, j in INERTIA_OF.items():
        if m in layer and j not in layer and layer[m] != before[m]:
            r0, r1 = math.sqrt(before[j] / before[m]), math.sqrt(before[j] / layer[m])
            out.append(f"{where} changes {m} ({before[m]:g} -> {layer[m]:g} kg) but not {j} "
                       f"({before[j]:g} kg m^2): the radius of gyration goes from {r0:.2f} to "
                       f"{r1:.2f} m; give {j} too if that is not meant")
    return out


def load(preset: str | None = None, files=(), overrides: dict | None = None,
         warn: bool = True) -> Loaded:
    """Parameters from a preset (default paper-2020), parameter files in order, then overrides
    (symbol -> value, e.g. from --set). Warnings (mass changed, inertia not) are also issued as
    UserWarning when ``warn``."""
    current = Parameters().as_dict()
    sources = default_sources()
    notes, warns = [], []
    layers = []
    if preset is not None:
        pf = read_file(preset_path(preset))
        layers.append((f"preset {preset}", pf))
    for f in files or ():
        layers.append((str(f), read_file(f)))
    for where, pf in layers:
        warns += _layer_warnings(current, pf.values, where)
        changed = sorted(k for k, v in pf.values.items() if v != current[k])
        current.update(pf.values)
        label = _layer_source(where, pf)
        sources.update({k: label for k in pf.values})
        note = f"{where}: {len(pf.values)} values ({len(changed)} differ from before)"
        if pf.convention == "full-vehicle":
            conv = ", ".join(f"{k} {a:g} -> {b:g}" for k, (a, b) in pf.converted.items())
            note += f"; full-vehicle values converted to per rail: {conv or 'none to convert'}"
        if pf.units:
            note += "; converted to the model's units: " + ", ".join(
                f"{k} {v:g} {u} -> {pf.values[k]:g} {Parameters.unit(k)}"
                for k, (v, u) in pf.units.items())
        if pf.meta.get("source"):
            note += f"; source: {pf.meta['source']}"
        notes.append(note)
    if overrides:
        ov = {}
        for k, v in overrides.items():
            if k not in current:
                close = difflib.get_close_matches(k, list(current), n=3)
                raise ParameterError(f"--set: unknown parameter symbol {k!r}"
                                     + (f" (did you mean {', '.join(close)}?)" if close else "")
                                     + "; `mbs params` lists the symbols")
            meta = Parameters.__dataclass_fields__[k].metadata
            ov[k] = _coerce(k, v, meta)
            _check(k, ov[k], meta)
        warns += _layer_warnings(current, ov, "--set")
        current.update(ov)
        sources.update({k: "--set" for k in ov})
        notes.append("--set: " + ", ".join(f"{k}={_show(v)}" for k, v in ov.items()))
    try:
        params = Parameters(**current)
    except ParameterError as exc:
        srcs = ", ".join(w for w, _ in layers) or "the defaults"
        raise ParameterError(f"parameters from {srcs}{' and --set' if overrides else ''}: {exc}") from None
    if warn:
        for w in warns:
            warnings.warn(w, UserWarning, stacklevel=2)
    return Loaded(params, notes, warns, sources)


def _toml_value(v) -> str:
    return ("true" if v else "false") if isinstance(v, bool) else repr(float(v))


def _show(v) -> str:
    return ("true" if v else "false") if isinstance(v, bool) else f"{v:g}"


def export_toml(path, params: Parameters | None = None, title: str = "",
                sources: dict | None = None) -> None:
    """Write ``params`` (default Table 1) as a commented TOML parameter file, atomically; each
    line cites ``sources[symbol]`` (where the value came from, ``Loaded.sources``), else the
    default's source."""
    params = params or Parameters()
    sources = {**default_sources(), **(sources or {})}
    values = params.as_dict()
    lines = ["# mbs parameter file (read with --params FILE.toml). Values in the model's",
             "# convention (per rail: one rail's half of the vehicle; see `mbs params`).",
             "# Each line: symbol = { value, unit }  # meaning; convention; source of the default"]
    if title:
        lines.insert(0, f"# {title}")
    lines += ['convention = "per-rail"', ""]
    for row in Parameters.info():
        k = row["symbol"]
        if not params.given(k):     # a placeholder stays one when the file is read back
            lines.append(f'# {k} = {{ value = {_toml_value(values[k])}, unit = "{row["unit"]}" }}'
                         f'  # placeholder default, not given: uncomment to give it')
            continue
        lines.append(f'{k} = {{ value = {_toml_value(values[k])}, unit = "{row["unit"]}" }}'
                     f'  # {row["meaning"]}; {row["convention"]}; {sources[k] or "-"}')
    lines += ["", "[meta]", f'source = {json.dumps(title or "mbs params --export")}', ""]
    from ..util.fileio import atomic_write
    with atomic_write(path, "w") as fh:
        fh.write("\n".join(lines))


def mass_rows(p: Parameters) -> list[str]:
    """The wheel and rotor masses the model uses, per rotor model (Parameters.wheelset_mass)."""
    lumped_rotor = ("in Mw" if p.Mw_includes_rotor else "not modelled (Mw is the wheelset alone)")
    return ["masses the model uses, per wheel / motor:",
            f"  lumped rotor (the paper's):  wheelset {p.wheelset_mass(False):g} kg, rotor "
            f"{p.rotor_mass(False):g} kg {lumped_rotor}",
            f"  --motor-rotor separate:      wheelset {p.wheelset_mass(True):g} kg "
            f"(Mw{' - Mr' if p.Mw_includes_rotor else ', kept'}), rotor {p.rotor_mass(True):g} kg "
            "on its bearings in the motor"]


def table(params: Parameters | None = None, sources: dict | None = None) -> str:
    """The ``mbs params`` listing: symbol, value, unit, convention, meaning, and the source of
    each value (``sources``, as export_toml)."""
    values = (params or Parameters()).as_dict()
    sources = {**default_sources(), **(sources or {})}
    rows = Parameters.info()
    out = [f"{'symbol':<7}{'value':>12}  {'unit':<8}{'convention':<15}meaning [source]"]
    for r in rows:
        v = values[r['symbol']]
        shown = _show(v) if isinstance(v, bool) else f"{v:.6g}"
        out.append(f"{r['symbol']:<7}{shown:>12}  {r['unit']:<8}{r['convention']:<15}"
                   f"{r['meaning']} [{sources[r['symbol']] or '-'}]")
    out += mass_rows(params or Parameters())
    out.append("per rail: half a whole body (full-vehicle files are halved); per wheel: half a "
               "wheelset; per side: one axle box / bogie side; per motor: one modelled motor; "
               "per rail seat: one rail, half a sleeper")
    return "\n".join(out)
