"""Command line: ``python -m mbs simulate | modes | params | compare | irregularity | animate | receptance``
(see ``--help`` of each)."""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from dataclasses import MISSING, dataclass, fields

from .util.blas import preset_single_thread

preset_single_thread()   # the `mbs` script: one BLAS thread, set before numpy is imported (mbs.util.blas)

import numpy as np  # noqa: E402

from .excitation import irregularity
from .physics.contact import TREADS
from .util.errors import ParameterError, SolverError
from . import engines
from .physics.scenario import Scenario, Spelling, refuse_ignored
from .physics import mounts, rubber
from .physics.parameters import Parameters, parse_assignments
from .simulation import DEFAULT_ENGINE, simulate
from .physics.slab import SLAB_BASES
from .physics.track import TRACK_OPTIONS
from .physics.rail import DEFAULT_RAIL, RAIL_OPTIONS
from .physics.vehicle import CARBODY_OPTIONS, MOTOR_OPTIONS, ROTOR_OPTIONS, carbody_bending_modes


_MOTOR_HELP = ("elastic: the paper's frame-mounted motor on its suspension (Km1, Km2, Cm1, Cm2) "
               "and bearing (Kmb); lumped: each motor rigidly part of its frame; isolated: the "
               "motors alone on fixed supports (no vehicle, track or irregularity)")
_ROTOR_HELP = ("lumped: the paper's rotor, part of the wheelset mass Mw, with the stator on the "
               "bearing Kmb; separate: each rotor a body (Mr, Jr) on two bearings (Kbr, Cbr at "
               "+-Lbr) in its stator, tied to its wheelset by the coupling (Kcp, Ccp), with the "
               "unbalanced magnetic pull of Rr, Lr, B0, g0 (docs/motor-rotor.md)")
_RAIL_HELP = ("the rail's beam theory on the ballasted and slab track: euler-bernoulli (the "
              "paper's) or timoshenko (shear Gr, kappa_r, Ar and rotary inertia; docs/rail.md); "
              "its damping is the loss factor eta_r (--set eta_r=0.02)")
_TREAD_HELP = ("wheel tread of the Hertz contact constant G: worn (G = 3.86e-8 R^-0.115) or "
               "conical (4.57e-8 R^-0.149), Zhai")


def _prog() -> str:
    """'mbs' when run as the installed script, 'python -m mbs' otherwise."""
    import os
    return "mbs" if os.path.basename(sys.argv[0] or "") == "mbs" else "python -m mbs"


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's --help shows its default, except where there is none to show (None, [],
    a required option): those say in words what happens without them."""

    def _get_help_string(self, action):
        if action.required or action.default is None or action.default == []:
            return action.help
        return super()._get_help_string(action)


# argparse takes "-1e-3" for an option (its negative-number pattern has no exponent), so that
# "--dt -1e-3" would read as a missing value instead of reaching the range check
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)


def _numbers_may_be_negative(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser._negative_number_matcher = _NEGATIVE_NUMBER
    return parser


def _parser() -> argparse.ArgumentParser:
    fmt = _Formatter
    ap = argparse.ArgumentParser(prog=_prog(), description=__doc__, formatter_class=fmt)
    sub = ap.add_subparsers(dest="command", required=True)
    add_parser = sub.add_parser
    sub.add_parser = lambda *a, **kw: _numbers_may_be_negative(add_parser(*a, **kw))

    sim = sub.add_parser("simulate", help="run one vehicle-track simulation and print a summary",
                         formatter_class=fmt)
    sim.add_argument("--engine", choices=engines.names(), default=DEFAULT_ENGINE,
                     help="exudyn or newmark (time domain), or spectral (expected RMS of the "
                          "linearised model, milliseconds, no maxima or histories)")
    sim.add_argument("--speed", type=float, default=250.0, metavar="KMH", help="train speed (km/h)")
    sim.add_argument("--duration", type=float, default=10.0, metavar="S", help="simulated time (s)")
    sim.add_argument("--dt", type=float, default=None, metavar="S",
                     help="time step (s) of the time-domain engines, default 5e-4 (the spectral "
                          "engine has none and refuses it)")
    sim.add_argument("--track", choices=TRACK_OPTIONS, default="ballasted",
                     help="ballasted (Zhai 2004: rail, sleepers, ballast), slab (CRTS II slab "
                          "track, docs/slab.md) or rigid (wheels on a rigid rail, the irregularity "
                          "only)")
    sim.add_argument("--slab-base", choices=SLAB_BASES, default=None,
                     help="slab track: rigid base (default), or an elastic base plate on the subgrade")
    sim.add_argument("--slab-modes", type=int, default=None,
                     help="slab track: slab beam modes (default 2 per fastener bay)")
    sim.add_argument("--irregularity", choices=irregularity.IRREGULARITY_OPTIONS, default=None,
                     help="default: german-low at >= 250 km/h, german-high below (the paper's choice)")
    sim.add_argument("--wavelengths", type=float, nargs=2, default=None, metavar=("MIN", "MAX"),
                     help="irregularity wavelength band (m); default 1-80 m, for cn-hsr its "
                          "validity band 2-200 m")
    sim.add_argument("--profile", metavar="FILE.csv", default=None,
                     help="measured vertical track profile (position m, level m positive = rail "
                          "lower; .csv or .npz, e.g. the file of `mbs irregularity`) instead of "
                          "the random one; band-filtered only if --wavelengths is given")
    sim.add_argument("--profile-start", type=float, default=None, metavar="X",
                     help="track position (m) of the profile's first sample; the leading wheel "
                          "starts at 0 (default: the first sample under the last wheelset)")
    sim.add_argument("--profile-filter", choices=("on", "off"), default=None,
                     help="band-filter the measured profile to --wavelengths (default: on only "
                          "when --wavelengths is given)")
    sim.add_argument("--seed", type=int, default=None, help="irregularity realisation (default 0)")
    sim.add_argument("--irregularity-scale", type=float, default=None, metavar="S",
                     help="multiplies the random profile (the spectral engine's input PSD by S^2)")
    sim.add_argument("--rail-dip", type=float, nargs=3, action="append", default=[],
                     metavar=("X", "DEPTH", "LENGTH"),
                     help="cosine rail dip centred at track position X (m), depth and length (m); "
                          "repeatable (the leading wheel starts at 0)")
    sim.add_argument("--dipped-joint", type=float, nargs=3, action="append", default=[],
                     metavar=("X", "DEPTH", "LENGTH"),
                     help="V-shaped dipped joint at X (m): two rail ends falling DEPTH (m) over "
                          "LENGTH / 2 each; repeatable")
    sim.add_argument("--wheel-flat", nargs=2, action="append", default=[], metavar=("I", "LENGTH"),
                     help="fresh (sharp-edged) flat of chord LENGTH (m) on wheelset I (1-4); repeatable")
    sim.add_argument("--rounded-flat", nargs=2, action="append", default=[], metavar=("I", "LENGTH"),
                     help="worn (rounded, haversine) flat of LENGTH (m), depth LENGTH^2/(16 R), on "
                          "wheelset I (1-4); repeatable")
    sim.add_argument("--wheel-polygon", nargs=3, action="append", default=[],
                     metavar=("I", "ORDER", "AMPLITUDE"),
                     help="out-of-roundness A cos(n phi) of ORDER n and AMPLITUDE A (m) on wheelset "
                          "I; repeatable")
    sim.add_argument("--motor", choices=MOTOR_OPTIONS, default="elastic", help=_MOTOR_HELP)
    sim.add_argument("--motor-rotor", choices=ROTOR_OPTIONS, default="lumped", help=_ROTOR_HELP)
    sim.add_argument("--mount-model", choices=rubber.MOUNT_MODELS, default=None,
                     help="the motor hangers: viscous (default, the paper's Km, Cm) or hysteretic "
                          "(rubber Km (1 + i eta) with the loss factors eta1, eta2 of --set, "
                          "in parallel with Cm: exact on the spectral engine, the causal rubber "
                          "with storage Km at f_Km as a Maxwell ladder on newmark; docs/mounts.md)")
    sim.add_argument("--rotor-speed", type=float, default=None, metavar="RAD_PER_S",
                     help="rotor speed (rad/s); default 392 rad/s at 200 km/h, proportional to speed")
    sim.add_argument("--eccentricity", type=float, default=None, metavar="M",
                     help="rotor eccentricity e (m), default 1.5e-4")
    sim.add_argument("--tread", choices=TREADS, default="worn", help=_TREAD_HELP)
    _add_carbody(sim)
    sim.add_argument("--discard", type=float, default=0.0, metavar="S",
                     help="leading seconds left out of the statistics. simulate reports the whole "
                          "run; the environment and the design search compare designs on short "
                          "runs and leave out min(0.5 s, duration / 4), so that the start from the "
                          "static equilibrium weighs the same for every design")
    sim.add_argument("--sleepers", type=int, default=None, metavar="N",
                     help="sleepers in the travelling track window (fastener bays on slab "
                          "track), default 60 ballasted (the convergence study, docs/model.md), "
                          "120 on slab track, 180 with --slab-base elastic (the window's "
                          "receptance within 1 %% of a long track's, docs/slab.md)")
    sim.add_argument("--modes", type=int, default=None, metavar="N",
                     help="rail modes of the track window, default 3 per sleeper bay")
    sim.add_argument("--recycle-track", choices=("on", "off"), default=None,
                     help="shift the track window with the vehicle one sleeper bay at a time "
                          "(default on); off: one fixed window, which must then hold the whole run")
    sim.add_argument("--beta", type=float, default=None,
                     help="Newmark beta of the time integration, default 0.25 (time-domain engines)")
    sim.add_argument("--gamma", type=float, default=None,
                     help="Newmark gamma of the time integration, default 0.5 (time-domain engines)")
    sim.add_argument("--rail", choices=RAIL_OPTIONS, default=None,
                     help=_RAIL_HELP)
    _add_set(sim)
    sim.add_argument("--output", metavar="FILE",
                     help="time histories (.npz or .csv; time 't' and every signal in SI units, "
                          "named in the file)")
    sim.add_argument("--json", metavar="FILE", help="inputs, metrics and wall time as JSON")
    sim.add_argument("--plot", metavar="FILE.png",
                     help="time histories and PSDs of motor 1, the car body and, on wheels, the "
                          "wheel-rail forces and rail deflections under the wheels")
    sim.add_argument("--quiet", action="store_true",
                     help="no progress bar (the summary table is still printed on stdout)")
    for option in _engine_options():
        sim.add_argument(option.cli, choices=option.choices, default=None, metavar=option.metavar,
                         help=option.help)

    an = sub.add_parser("animate", help="side-view animation of a run saved with --output .npz",
                        formatter_class=fmt)
    an.add_argument("npz", help="time histories written by 'simulate --output run.npz'")
    an.add_argument("--out", required=True, metavar="FILE",
                    help="animation file: .gif (Pillow) or .mp4 (needs ffmpeg)")
    an.add_argument("--exaggeration", type=float, default=None, metavar="F",
                    help="displacement scale factor of the drawing (default: chosen so that the "
                         "largest displacement is drawn as 0.25 m)")
    an.add_argument("--fps", type=int, default=20, help="frames per second of the animation")
    an.add_argument("--slowdown", type=float, default=10.0, metavar="X",
                    help="playback slower than real time by this factor")
    an.add_argument("--start", type=float, default=0.0, metavar="S", help="first simulated time")
    an.add_argument("--length", type=float, default=1.0, metavar="S",
                    help="simulated seconds animated (from --start)")
    from .analysis.animate import MAX_FRAMES
    an.add_argument("--max-frames", type=int, default=MAX_FRAMES, metavar="N",
                    help="refuse more frames than this (length x slowdown x fps; each takes "
                         "tens of ms to draw, the count and time are stated first)")

    md = sub.add_parser("modes", help="eigen analysis of the vehicle on the rigid track "
                                      "(--track: also standing on a track)",
                        formatter_class=fmt)
    md.add_argument("--motor", choices=MOTOR_OPTIONS, default="elastic", help=_MOTOR_HELP)
    md.add_argument("--motor-rotor", choices=ROTOR_OPTIONS, default="lumped", help=_ROTOR_HELP)
    md.add_argument("--tread", choices=TREADS, default="worn",
                    help=_TREAD_HELP + " (the modes use its stiffness at the static wheel load)")
    _add_carbody(md)
    md.add_argument("--track", choices=TRACK_OPTIONS, default="rigid",
                    help="rigid: the vehicle alone (the table); ballasted or slab: also the modes of "
                         "the vehicle standing on that track's window (wheelsets on the track)")
    md.add_argument("--slab-base", choices=SLAB_BASES, default="rigid")
    _add_set(md)
    md.add_argument("--json", metavar="FILE",
                    help="frequencies, damping ratios and mode shapes (per coordinate) as JSON")
    md.add_argument("--plot", metavar="FILE.png", help="mode shapes of the first modes")
    md.add_argument("--plot-modes", type=int, default=6, metavar="N",
                    help="how many modes --plot shows")

    pa = sub.add_parser("params", help="list the parameters (symbol, value, unit, convention, "
                        "meaning, source) or export them as a commented TOML file",
                        formatter_class=fmt)
    _add_set(pa)
    pa.add_argument("--export", metavar="FILE.toml",
                    help="write the parameters as a TOML file that --params reads back")

    cp = sub.add_parser("compare", help="a measured record against a run's signal: band RMS and "
                        "maxima, octave-band PSD ratios, overlay plot", formatter_class=fmt)
    cp.add_argument("measured", metavar="MEASURED.csv",
                    help="time (s), value (SI unit of the signal; a header in g is converted)")
    cp.add_argument("run", metavar="RUN.npz", help="a run's --output (.npz or .csv)")
    cp.add_argument("--signal", default="motor1_z_acc", help="signal name of the run")
    cp.add_argument("--band", type=float, nargs=2, action="append", default=None,
                    metavar=("LO", "HI"), help="band (Hz) for RMS and maxima; repeatable (default: "
                    "the common band and 1-10, 10-100, 100-400 Hz where they fit)")
    cp.add_argument("--discard", type=float, default=0.0, metavar="S",
                    help="leading seconds of the run left out")
    cp.add_argument("--json", metavar="FILE", help="the comparison as JSON")
    cp.add_argument("--plot", metavar="FILE.png", help="PSD overlay, octave ratios, histograms")

    ir = sub.add_parser("irregularity", help="write a random track irregularity sample",
                        formatter_class=fmt)
    ir.add_argument("--spectrum", choices=tuple(irregularity.SPECTRA), default="german-high",
                    help="German low/high interference (the paper's Table 2), FRA class 1-6 or "
                         "cn-hsr")
    ir.add_argument("--length", type=float, default=1000.0, metavar="M",
                    help="track length sampled from --start (m)")
    ir.add_argument("--dx", type=float, default=0.25, metavar="M",
                    help="output sampling step (m); at most half the shortest wavelength")
    ir.add_argument("--start", type=float, default=0.0, metavar="X",
                    help="track position (m) of the first sample (the simulated profile starts "
                         f"at {irregularity.PROFILE_START:g} m; the last wheelset of the default "
                         "vehicle starts at -20.4 m)")
    ir.add_argument("--seed", type=int, default=0,
                    help="realisation; with the same spectrum, band and seed, simulate's wheels run "
                         "on this profile (while both cover less than 4 km)")
    ir.add_argument("--wavelengths", type=float, nargs=2, default=None, metavar=("MIN", "MAX"),
                    help="wavelength band (m); default 1-80 m, for cn-hsr 2-200 m")
    ir.add_argument("--output", metavar="FILE", required=True,
                    help="FILE.csv: '#' comment lines (units, sign), then columns x,z (m, z "
                         "positive down); FILE.npz: arrays x, z and a 'units' entry")

    ca = sub.add_parser("cache", help="the spectral engine's receptance cache ($MBS_CACHE or "
                                      "~/.cache/mbs): show its size, or delete it", formatter_class=fmt)
    ca.add_argument("action", choices=("info", "clear"))
    _add_receptance(sub, fmt)
    ap.subcommands = sub.choices        # name -> its parser (main's option suggestions)
    return ap


def _add_carbody(p):
    p.add_argument("--carbody", choices=CARBODY_OPTIONS, default="rigid",
                   help="rigid (the paper's) or flexible: a free-free beam (Lcar, EIc, zeta_c)")
    p.add_argument("--carbody-modes", type=int, default=None, metavar="N",
                   help="bending modes of the flexible car body (1-6), default 2; only with "
                        "--carbody flexible")


def _add_set(p):
    from .physics.paramfiles import preset_names
    p.add_argument("--preset", choices=preset_names(), default=None,
                   help="published vehicle to start from (default paper-2020, Table 1); "
                        "`mbs params --preset NAME` lists its values")
    p.add_argument("--params", action="append", default=[], metavar="FILE",
                   help="parameter file (.toml or .json, or a run's --json record); repeatable, "
                        "later files and --set override earlier ones")
    p.add_argument("--set", action="append", default=[], metavar="SYMBOL=VALUE",
                   help="override a parameter by its symbol (repeatable); `mbs params` lists "
                        "the symbols with units and meanings")
    from .physics.mounts import BASE_VALUES, MOUNTS
    p.add_argument("--mount", choices=MOUNTS, default=None,
                   help="motor mount technology (mbs.physics.mounts): viscous (default, the "
                        "paper's Km, Cm), elastomer (Km1, Km2 with loss factors eta1, eta2: Cm "
                        "= eta Km / omega_ref) or hydraulic (elastomer plus dampers Ch1, Ch2)")
    p.add_argument("--mount-set", action="append", default=[], metavar="VAR=VALUE",
                   help="a variable of the --mount; defaults "
                        + ", ".join(f"{k} {v:g}" for k, v in BASE_VALUES.items())
                        + ", and the run says which defaults it used; repeatable")
    p.add_argument("--mount-reference", default=None, metavar="pitch|bounce|HZ",
                   help="omega_ref of the elastomer's equivalent damping: the motor's pitch "
                        "(default) or bounce frequency on its mounts, or a frequency in Hz")


def _loaded(args, overrides: dict | None = None):
    """Parameters of --preset, --params and --set (or ``overrides`` for --set's), with their
    notes (printed by the caller)."""
    from .physics.paramfiles import load
    overrides = parse_assignments(args.set) if overrides is None else dict(overrides)
    if getattr(args, "eccentricity", None) is not None:
        overrides["e"] = args.eccentricity
    loaded = load(getattr(args, "preset", None), getattr(args, "params", ()), overrides, warn=False)
    return _mounted(args, loaded, overrides)


def _mounted(args, loaded, overrides: dict):
    """``loaded`` with the hangers of --mount (mbs.physics.mounts.apply), its --mount-set values
    and --mount-reference; those without an elastomer or hydraulic mount are refused (ignored),
    and so is --set Cm1 / Cm2 with one (the loss factors give them)."""
    mount = getattr(args, "mount", None) or "viscous"
    values = {k: _float("--mount-set", v) for k, v in parse_assignments(args.mount_set).items()}
    reference = args.mount_reference
    if mount == "viscous":
        for option, given in (("--mount-set", values), ("--mount-reference", reference)):
            if given:
                raise ParameterError(f"{option}: applies to --mount elastomer or hydraulic only "
                                     "(the viscous mount has Cm1, Cm2 as parameters: --set); "
                                     "leave it out")
        if (getattr(args, "mount_model", None) == "hysteretic"
                and loaded.params.eta1 == 0.0 and loaded.params.eta2 == 0.0):
            raise ParameterError("--mount-model hysteretic: the hangers have no loss factor "
                                 "(eta1 = eta2 = 0), so the rubber would be the viscous model; "
                                 "give --set eta1=... (or --mount elastomer|hydraulic), or leave "
                                 "it out")
        return loaded
    damping = [k for k in ("Cm1", "Cm2") if k in overrides]
    if damping:
        raise ParameterError(f"--set {', '.join(damping)}: with --mount {mount} the damping "
                             "follows from the loss factors (--mount-set eta1=...); leave it out")
    losses = [k for k in ("eta1", "eta2") if k in overrides]
    if losses:
        raise ParameterError(f"--set {', '.join(losses)}: with --mount {mount} the loss factors "
                             f"are the mount's (--mount-set {losses[0]}=...); leave it out")
    if reference is not None:
        try:
            reference = float(reference)
        except ValueError:
            pass
    params, record = mounts.apply(mount, loaded.params, values,
                                  mounts.DEFAULT_REFERENCE if reference is None else reference,
                                  getattr(args, "mount_model", None) or "viscous")
    loaded.params = params
    loaded.mount = record       # the run's record of the mount (Result.inputs["mount"])
    dampers = (f"; dampers Ch1 {record.get('Ch1', 0.0):g}, Ch2 {record.get('Ch2', 0.0):g} N s/m"
               if mount == "hydraulic" else "")
    if record.get("mount_model") != "hysteretic":     # the viscous stand-in: Cm = eta Km / omega_ref
        loaded.notes.append(
            f"--mount {mount}: Cm1 = {record['Cm1']:.4g}, Cm2 = {record['Cm2']:.4g} N s/m (eta1 "
            f"{record['eta1']:g}, eta2 {record['eta2']:g} at omega_ref {record['reference_hz']:.3g} "
            f"Hz, {record['reference']}{dampers})")
    else:                               # hysteretic: the loss factors themselves
        loaded.notes.append(f"--mount {mount}: rubber hangers, eta1 {record['eta1']:g}, eta2 "
                            f"{record['eta2']:g} (--mount-model hysteretic), storage Km at "
                            f"{record['reference_hz']:.3g} Hz ({record['reference']}){dampers}")
    if record.get("defaults"):          # the mount's variables --mount-set did not give
        loaded.notes.append(f"--mount {mount}: not given by --mount-set, so the base design's "
                            + ", ".join(f"{k} {v:g}" for k, v in record["defaults"].items())
                            + " (mbs.physics.mounts.BASE_VALUES)")
    for k in ("Cm1", "Cm2"):
        loaded.sources[k] = f"--mount {mount}"
    if record.get("reference_clamped"):
        loaded.warnings.append(f"--mount {mount}: the mount's own frequency lies outside "
                               f"{mounts.REFERENCE_RANGE_HZ} Hz; omega_ref taken at "
                               f"{record['reference_hz']:g} Hz, the nearest end (outside the "
                               "method's validity)")
    return loaded


def _params(args) -> Parameters:
    loaded = _loaded(args)
    _print_param_notes(loaded)
    return loaded.params


def _print_param_notes(loaded) -> None:
    for w in loaded.warnings:
        print(f"warning: {w}", file=sys.stderr)
    for n in loaded.notes:
        if not n.startswith("preset paper-2020"):
            print(f"parameters: {n}")


def _check_output(option: str, path: str | None, suffixes: tuple) -> None:
    """Refuse, before any work, an output file in a missing or unwritable folder, a name that is
    a folder, a block device or socket, or a wrong extension. An existing character device or
    FIFO (/dev/null, /dev/stdout) is written through, not replaced (mbs.util.fileio)."""
    if path is None:
        return
    import os
    from pathlib import Path

    from .util.fileio import output_kind, writable_folder
    p = Path(path)
    if p.is_dir() or path.endswith((os.sep, "/")):
        raise ParameterError(f"{option}: {path!r} is a folder; give a file name")
    kind = output_kind(p)
    if kind == "through":
        return
    if kind == "refused":
        raise ParameterError(f"{option}: {path!r} is not a regular file (a block device or a "
                             "socket); it is not written over; give a file name")
    if suffixes and p.suffix.lower() not in suffixes:
        raise ParameterError(f"{option}: {path!r} must end in {' or '.join(suffixes)}")
    if not p.parent.is_dir():
        raise ParameterError(f"{option}: the folder {str(p.parent)!r} does not exist")
    why = writable_folder(p.parent)
    if why:
        raise ParameterError(f"{option}: {path!r} cannot be written: {why}")


def _input_paths(inputs) -> list[tuple[str, str]]:
    """(option, path) of the given inputs; an option may give a list of paths."""
    out = []
    for option, value in inputs:
        for path in (value if isinstance(value, (list, tuple)) else (value,)):
            if path is not None:
                out.append((option, str(path)))
    return out


def _check_outputs(*specs, inputs=()) -> None:
    """``_check_output`` for each (option, path, suffixes), one file per name (two options
    naming one file would leave only the last written), and no output that is one of the
    command's ``inputs`` ((option, path or list of paths), compared by device and inode, so
    also through links): it would be destroyed before or while it is read. Inputs that are
    not regular files (a FIFO would block forever) are refused too."""
    import os

    from .util.fileio import check_input, output_kind, same_file
    given = _input_paths(inputs)
    for option, path in given:
        check_input(path, option)
    seen = {}
    for option, path, suffixes in specs:
        _check_output(option, path, suffixes)
        if path is None or output_kind(path) == "through":
            continue
        for in_option, in_path in given:
            if same_file(path, in_path):
                raise ParameterError(
                    f"{option} {path!r} is the input {in_option} {in_path!r}: writing it would "
                    "destroy the input; give the output another name")
        real = os.path.realpath(path)
        if real in seen:
            raise ParameterError(f"{option} and {seen[real]} name the same file {path!r}; give "
                                 "each output its own name")
        seen[real] = option


def _check_folder(option: str, path: str | None) -> None:
    """An output folder: an existing folder, or one that can be made (it is made now)."""
    if path is None:
        return
    from pathlib import Path

    from .util.fileio import writable_folder
    if Path(path).exists() and not Path(path).is_dir():
        raise ParameterError(f"{option}: {path!r} exists and is not a folder; give a folder name")
    why = writable_folder(path)
    if why:
        raise ParameterError(f"{option}: files cannot be written in the folder {path!r}: {why}")


def _integer(option: str, name: str, text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ParameterError(f"{option}: {name} must be an integer, got {text!r}") from None


def _float(option: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ParameterError(f"{option}: {text!r} is not a number") from None


def _write_all(writers) -> int:
    """Run each (path, write) pair; report every file written or failed on stderr. Returns the
    exit status: 1 if a write failed (the others are still written)."""
    status = 0
    for path, write in writers:
        try:
            write(path)
            print(f"wrote {path}", file=sys.stderr)
        except OSError as exc:
            print(f"error: could not write {path}: {exc}", file=sys.stderr)
            status = 1
    return status


def _carbody_modes(args) -> int:
    """The car body's bending coordinates; --carbody-modes without a flexible car body is refused
    (it would be ignored)."""
    if args.carbody_modes is not None and args.carbody != "flexible":
        raise ParameterError("--carbody-modes: applies to --carbody flexible only (the rigid car "
                             "body has no bending modes)")
    return carbody_bending_modes(args.carbody, 2 if args.carbody_modes is None else args.carbody_modes)


@dataclass(frozen=True)
class _ScenarioOption:
    """A command-line option of ``simulate`` and the Scenario field it sets. ``convert``:
    (parsed value, option) -> the field's value (None: as parsed). Options that share a field
    (--rail-dip and --dipped-joint: rail_dips) add their tuples up, in this table's order."""
    option: str
    field: str
    convert: Callable | None = None

    @property
    def dest(self) -> str:
        return _dest(self.option)


def _dest(option: str) -> str:
    return option[2:].replace("-", "_")


def _dips(shape: str):
    return lambda given, option: tuple((*d, shape) for d in given)


def _flats(shape: str):
    return lambda given, option: tuple((_integer(option, "I", i), _float(option, length), shape)
                                       for i, length in given)


def _polygons(given, option) -> tuple:
    return tuple((_integer(option, "I", i), _integer(option, "ORDER", n), _float(option, a))
                 for i, n, a in given)


# The one table of `simulate`'s scenario options. An option left out (None, or an empty list)
# leaves its field at the Scenario's default, which is the option's documented default.
SCENARIO_OPTIONS = (
    _ScenarioOption("--speed", "speed_kmh"), _ScenarioOption("--duration", "duration"),
    _ScenarioOption("--dt", "dt"), _ScenarioOption("--track", "track"),
    _ScenarioOption("--slab-base", "slab_base"), _ScenarioOption("--slab-modes", "slab_modes"),
    _ScenarioOption("--irregularity", "irregularity"),
    _ScenarioOption("--wavelengths", "wavelengths", lambda given, option: tuple(given)),
    _ScenarioOption("--profile", "profile"), _ScenarioOption("--profile-start", "profile_start"),
    _ScenarioOption("--profile-filter", "profile_filter", lambda given, option: given == "on"),
    _ScenarioOption("--seed", "seed"),
    _ScenarioOption("--irregularity-scale", "irregularity_scale"),
    _ScenarioOption("--rail-dip", "rail_dips", _dips("cosine")),
    _ScenarioOption("--dipped-joint", "rail_dips", _dips("joint")),
    _ScenarioOption("--wheel-flat", "wheel_flats", _flats("sharp")),
    _ScenarioOption("--rounded-flat", "wheel_flats", _flats("rounded")),
    _ScenarioOption("--wheel-polygon", "wheel_polygons", _polygons),
    _ScenarioOption("--motor", "motor"), _ScenarioOption("--motor-rotor", "motor_rotor"),
    _ScenarioOption("--rotor-speed", "rotor_speed"), _ScenarioOption("--tread", "tread"),
    _ScenarioOption("--carbody", "carbody"), _ScenarioOption("--carbody-modes", "carbody_modes"),
    _ScenarioOption("--discard", "discard"), _ScenarioOption("--sleepers", "n_sleepers"),
    _ScenarioOption("--modes", "n_modes"), _ScenarioOption("--rail", "rail"),
    _ScenarioOption("--recycle-track", "recycle_track", lambda given, option: given == "on"),
    _ScenarioOption("--beta", "newmark_beta"),
    _ScenarioOption("--gamma", "newmark_gamma"),
    _ScenarioOption("--mount-model", "mount_model"),
)


def _given(value) -> bool:
    return value is not None and not (isinstance(value, list) and not value)


def _options_of(name: str) -> list[str]:
    """The command-line options of a Scenario field (or of another input, as "output")."""
    return [o.option for o in SCENARIO_OPTIONS if o.field == name] or ["--" + name.replace("_", "-")]


class _OptionSpelling(Spelling):
    """The Scenario's refusals in the command line's words: --track slab, not track='slab'."""

    def name(self, field: str) -> str:
        return _options_of(field)[0]

    def setting(self, field: str, value) -> str:
        return f"{self.name(field)} {value}"

    def value(self, value) -> str:
        return str(value)


def _scenario_values(args) -> tuple[dict, set]:
    """The Scenario's fields as the options give them (over its defaults, unconverted) and the
    fields whose options were given."""
    values = {f.name: f.default for f in fields(Scenario) if f.default is not MISSING}
    given = set()
    for o in SCENARIO_OPTIONS:
        value = getattr(args, o.dest)
        if _given(value) and o.field not in given:  # the rules read the simple fields only
            values[o.field] = value
            given.add(o.field)
    return values, given


def _scenario(args, params: Parameters) -> Scenario:
    """The Scenario of ``simulate``'s options (SCENARIO_OPTIONS) on ``params``."""
    kw = {}
    for o in SCENARIO_OPTIONS:
        value = getattr(args, o.dest)
        if not _given(value):
            continue
        value = o.convert(value, o.option) if o.convert else value
        kw[o.field] = kw[o.field] + value if o.field in kw else value
    return Scenario(params=params, **kw)


def _engine_options(engine: str | None = None) -> list:
    """The command-line options (mbs.engines.protocol.Option with a ``cli``) of ``engine``, or
    of every registered engine (each command-line option once)."""
    found = {}
    for name in (engine,) if engine else engines.names():
        for option in engines.get(name).options:
            if option.cli:
                found.setdefault(option.cli, option)
    return list(found.values())


def _refuse_for_engine(args) -> None:
    """The selected engine's refusals (mbs.engines.protocol.Refusal) of options given, and
    --seed for a seed-free engine (its result is the ensemble of every realisation)."""
    engine = engines.get(args.engine)
    if engine.seed_free and getattr(args, "seed", None) is not None:
        raise ParameterError(f"--seed: the {args.engine} engine's result does not depend on the "
                             "realisation (it is the expected value over all of them); leave "
                             "it out, or use a time-domain engine")
    for refusal in engine.refusals:
        options = [o for name in refusal.inputs for o in _options_of(name)]
        if any(_given(getattr(args, _dest(o), None)) for o in options):
            names = ", ".join(options)
            raise ParameterError(f"{names}: {refusal.why.format(names=names)}")


def _run_options(args) -> dict:
    """The selected engine's options as given (keyword -> value); another engine's option given
    is refused, naming the engines it applies to."""
    own = {o.cli for o in _engine_options(args.engine)}
    for option in _engine_options():
        if option.cli not in own and getattr(args, _dest(option.cli)) is not None:
            owners = [n for n in engines.names()
                      if any(o.cli == option.cli for o in engines.get(n).options)]
            raise ParameterError(f"{option.cli} applies to the {' or '.join(owners)} engine only "
                                 f"(--engine {owners[0]}), not {args.engine!r}")
    return {o.name: getattr(args, _dest(o.cli)) for o in _engine_options(args.engine)
            if getattr(args, _dest(o.cli)) is not None}


def _check_run_outputs(args) -> list[str]:
    """Refuse, before any work, outputs that cannot be written; returns the engines' output
    options given (reported as written after the run)."""
    declared = [o for o in _engine_options() if o.output]
    _check_outputs(("--output", args.output, (".npz", ".csv")), ("--json", args.json, ()),
                   ("--plot", args.plot, (".png", ".pdf", ".svg")),
                   *((o.cli, getattr(args, _dest(o.cli)), ()) for o in declared
                     if o.output == "file"),
                   inputs=(("--profile", args.profile), ("--params", args.params)))
    for o in declared:
        if o.output == "folder":
            _check_folder(o.cli, getattr(args, _dest(o.cli)))
    return [o.cli for o in declared if getattr(args, _dest(o.cli)) is not None]


def _written_files(option: str, path: str, kind: str, since: float) -> tuple[list, str | None]:
    """(files an engine's output option wrote in this run, what is wrong with them or None).
    A file output must be a non-empty text file written since ``since``, ending with a whole
    line; a folder output must hold such files, and as text tables (one row a sample, every sensor
    sampled alike) all of one number of rows: a full disk leaves empty or short files behind."""
    import os
    from pathlib import Path
    if kind == "file":
        files = [Path(path)] if os.path.isfile(path) else []
    else:
        files = sorted(f for f in Path(path).iterdir() if f.is_file()) if os.path.isdir(path) else []
    files = [f for f in files if f.stat().st_mtime >= since - 1.0]
    if not files:
        return files, "nothing was written"
    empty = [f.name for f in files if f.stat().st_size == 0]
    if empty:
        return files, (f"{len(empty)} of {len(files)} files are empty ({', '.join(empty[:4])}"
                       f"{', ...' if len(empty) > 4 else ''}); the disk may be full")
    torn = []
    for f in files:
        with open(f, "rb") as fh:
            fh.seek(-1, 2)
            if fh.read(1) != b"\n":
                torn.append(f.name)
    if torn:
        return files, (f"{len(torn)} of {len(files)} files end mid-line ({', '.join(torn[:4])}"
                       f"{', ...' if len(torn) > 4 else ''}); the disk may be full")
    if kind == "folder":
        rows = {}
        for f in files:
            with open(f, "rb") as fh:
                rows[f.name] = sum(chunk.count(b"\n") for chunk in iter(lambda: fh.read(1 << 20), b""))
        most = max(rows.values())
        short = [n for n, r in rows.items() if r < most]
        if short:
            return files, (f"{len(short)} of {len(files)} files are shorter than the others "
                           f"({', '.join(short[:4])}{', ...' if len(short) > 4 else ''}: fewer "
                           f"than {most} lines); the disk may be full")
    return files, None


def _verify_engine_outputs(args, written: list[str], since: float) -> set:
    """The engines' output options given whose files are missing, empty or short (reported as
    errors, not as written: an engine's own writer, Exudyn's, does not fail on a full disk)."""
    kinds = {o.cli: o.output for o in _engine_options() if o.output}
    failed = set()
    for option in written:
        path = getattr(args, _dest(option))
        _, why = _written_files(option, path, kinds[option], since)
        if why:
            print(f"error: could not write {option} {path}: {why}", file=sys.stderr)
            failed.add(option)
    return failed


def _simulate(args) -> int:
    written = _check_run_outputs(args)
    _refuse_for_engine(args)
    values, given = _scenario_values(args)
    refuse_ignored(values, lambda rule: rule.field in given, _OptionSpelling())
    _carbody_modes(args)
    loaded = _loaded(args)
    mount = loaded.mount
    _print_param_notes(loaded)
    sc = _scenario(args, loaded.params)
    options = _run_options(args)
    import time
    started = time.time()
    res = simulate(sc, engine=args.engine, progress=False if args.quiet else None, **options)
    failed = _verify_engine_outputs(args, written, started)
    for option in written:
        if option not in failed:
            print(f"wrote {getattr(args, _dest(option))}", file=sys.stderr)
    res.inputs["parameter_sources"] = loaded.record()
    if mount is not None:
        res.inputs["mount"] = mount
    print(res.summary())
    for w in res.warnings:              # also in the JSON ("warnings", "outside_validity")
        print(f"warning: {w}", file=sys.stderr)
    writers = [(path, write) for path, write in ((args.json, res.to_json), (args.output, getattr(res, "save", None)),
                                                 (args.plot, res.plot)) if path]
    return max(_write_all(writers), 1 if failed else 0)


def _modes(args) -> int:
    _check_outputs(("--json", args.json, ()), ("--plot", args.plot, (".png", ".pdf", ".svg")),
                   inputs=(("--params", args.params),))
    if args.plot_modes < 1:
        raise ParameterError(f"--plot-modes must be at least 1, got {args.plot_modes}")
    from .analysis.modes import modal_table, plot_modes
    params, modes = _params(args), _carbody_modes(args)
    # the checks of a run on the same vehicle and track (a zero stiffness that leaves a body or
    # a track layer unsupported, values out of range), so that modes refuses what simulate does
    Scenario(params=params, motor=args.motor, tread=args.tread, carbody=args.carbody,
             carbody_modes=modes or 2, track=args.track, slab_base=args.slab_base,
             motor_rotor=args.motor_rotor)
    table = modal_table(params, args.motor, args.tread, modes, args.motor_rotor)
    print("undamped eigenfrequencies [Hz]: " + ", ".join(f"{f:.3f}" for f in table["undamped_frequencies_hz"]))
    print(f"{'#':>3} {'f_n [Hz]':>10} {'f_d [Hz]':>10} {'zeta':>8} {'fore-aft':>14}  label")
    for i, m in enumerate(table["modes"], 1):
        print(f"{i:3d} {m['frequency_hz']:10.3f} {m['damped_frequency_hz']:10.3f} "
              f"{m['damping_ratio']:8.4f} {m['symmetry'] or '-':>14}  {m['label']}")
    for m in table["overdamped"]:
        print(f"overdamped: decay rate {m['decay_rate_per_s']:.2f} 1/s  {m['label']}")
    if args.track != "rigid":
        from .analysis.modes import on_track_modes
        on = on_track_modes(params, args.motor, args.tread, modes, args.track, args.slab_base,
                            args.motor_rotor)
        table["on_track"] = {"track": args.track, "modes": on}
        print(f"\nstanding on the {args.track} track (modes with >= 30 % of their kinetic energy in "
              "the vehicle):")
        print(f"{'#':>3} {'f_n [Hz]':>10} {'f_d [Hz]':>10} {'zeta':>8} {'track':>6}  label")
        for i, m in enumerate([m for m in on if not m["overdamped"]], 1):
            print(f"{i:3d} {m['frequency_hz']:10.3f} {m['damped_frequency_hz']:10.3f} "
                  f"{m['damping_ratio']:8.4f} {m['track_share']:6.2f}  {m['label']}")
    from .util.fileio import atomic_write

    def write_json(path):
        with atomic_write(path, "w") as f:
            f.write(json.dumps(table, indent=2))
    writers = [(args.json, write_json),
               (args.plot, lambda path: plot_modes(table, path, args.plot_modes, args.track,
                                                   params))]
    return _write_all([(path, write) for path, write in writers if path])


IRREGULARITY_CONVENTION = "z positive down (rail below its design level)"


def _irregularity(args) -> int:
    _check_outputs(("--output", args.output, (".csv", ".npz")))
    if not (np.isfinite(args.dx) and 0 < args.dx <= 10.0):
        raise ParameterError(f"--dx must be in (0, 10] m, got {args.dx}")
    if not (np.isfinite(args.length) and 0 < args.length <= 1e6):
        raise ParameterError(f"--length must be in (0, 1e6] m, got {args.length}")
    if not (np.isfinite(args.start) and irregularity.PROFILE_START <= args.start):
        raise ParameterError(f"--start must be >= {irregularity.PROFILE_START:g} m (where the "
                             f"simulated profile begins), got {args.start}")
    band = tuple(args.wavelengths) if args.wavelengths else irregularity.default_band(args.spectrum)
    shortest, _ = irregularity.check_band(band)
    if args.dx > shortest / 2:
        raise ParameterError(
            f"--dx {args.dx} m is too coarse for the shortest wavelength {shortest:g} m: the samples "
            f"would alias it; use --dx <= {shortest / 2:g} m (or a longer --wavelengths MIN)")
    _check_irregularity_memory(args)
    if args.dx > shortest / 4:
        print(f"warning: --dx {args.dx} m gives fewer than 4 samples per shortest wavelength "
              f"({shortest:g} m): linear interpolation between them is poor", file=sys.stderr)
    prof = irregularity.sample(args.spectrum, args.start + args.length - irregularity.PROFILE_START,
                               args.seed, band)
    x = args.start + np.arange(0.0, args.length + 0.5 * args.dx, args.dx)
    z = prof(x)
    what = (f"{args.spectrum} track irregularity, seed {args.seed}, wavelengths "
            f"{band[0]:g}-{band[1]:g} m")

    from .util.fileio import atomic_path, atomic_write

    def write(path):
        if path.lower().endswith(".npz"):
            meta = {"units": {"x": "m", "z": "m"}, "convention": IRREGULARITY_CONVENTION,
                    "description": what}
            with atomic_write(path, "wb") as f:    # a file object: numpy adds no second suffix
                np.savez_compressed(f, x=x, z=z, units=np.array(json.dumps(meta)))
        else:
            with atomic_path(path) as tmp:
                np.savetxt(tmp, np.column_stack([x, z]), delimiter=",", comments="", fmt="%.9e",
                           header=f"# {what}; x: track position [m], z: vertical irregularity "
                                  f"[m], {IRREGULARITY_CONVENTION}\nx,z")
    status = _write_all([(args.output, write)])
    if status == 0:
        print(f"{len(x)} points, RMS {np.std(z) * 1e3:.3f} mm of this sample ({args.length:g} m, "
              f"wavelengths {band[0]:g}-{band[1]:g} m; the spectrum's own RMS over that band is "
              f"{irregularity.band_rms(args.spectrum, band) * 1e3:.3f} mm)", file=sys.stderr)
    return status


IRREGULARITY_BYTES_PER_POINT = 96   # x, z, the interpolation's temporaries, the CSV's columns
                                    # (tracemalloc peak 80 B a point, 1e6 points)


def _check_irregularity_memory(args) -> None:
    """Refuse, before any work, a sample whose arrays would not fit in the memory available
    (as simulate's check_memory does for its histories)."""
    from .util import memory
    points = math.floor(args.length / args.dx) + 1
    need, have = points * IRREGULARITY_BYTES_PER_POINT, memory.available_memory()
    if have is not None and need > have:
        raise ParameterError(
            f"--length {args.length:g} m at --dx {args.dx:g} m is {points:.4g} points, about "
            f"{need / 1e9:.3g} GB in memory, more than the {have / 1e9:.1f} GB available (free "
            "memory, the process's ulimit -v and its cgroup's limit): raise --dx or shorten "
            "--length")


def _animate(args) -> int:
    _check_outputs(("--out", args.out, (".gif", ".mp4")), inputs=(("NPZ", args.npz),))
    from .analysis.animate import animate
    factor = animate(args.npz, args.out, exaggeration=args.exaggeration, fps=args.fps,
                     slowdown=args.slowdown, start=args.start, length=args.length,
                     max_frames=args.max_frames)
    print(f"wrote {args.out} (displacements x {factor:g})", file=sys.stderr)
    return 0


def _cache(args) -> int:
    from .engines.spectral import receptance
    if args.action == "clear":
        n = receptance.clear_cache()
        print(f"deleted {n} file{'s' * (n != 1)} from {receptance.cache_dir()}")
        return 0
    info = receptance.cache_info()
    print(f"{info['folder']}: {info['files']} file{'s' * (info['files'] != 1)}, "
          f"{info['bytes'] / 1e6:.1f} MB (least recently used files go beyond "
          f"{info['limit_bytes'] / 1e6:.0f} MB, $MBS_CACHE_MAX_MB)")
    return 0


def _add_receptance(sub, fmt) -> None:
    """The `receptance` subcommand's options."""
    re_ = sub.add_parser("receptance", help="the track's point receptance at rest (over a support "
                                            "and at mid-span), with its resonances",
                         formatter_class=fmt)
    re_.add_argument("--track", choices=("ballasted", "slab"), default="ballasted")
    re_.add_argument("--slab-base", choices=SLAB_BASES, default=None,
                     help="slab track's base (--track slab only), default rigid")
    re_.add_argument("--rail", choices=RAIL_OPTIONS, default=DEFAULT_RAIL, help=_RAIL_HELP)
    re_.add_argument("--sleepers", type=int, default=None,
                     help="bays of the window, default the track's (60 ballasted, 120/180 slab)")
    re_.add_argument("--modes", type=int, default=None,
                     help="rail modes of the window, default 3 per bay")
    re_.add_argument("--freq", type=float, nargs=2, default=(10.0, 2000.0),
                     metavar=("FMIN", "FMAX"), help="frequency band (Hz), log-spaced")
    re_.add_argument("--n-freq", type=int, default=800, metavar="N",
                     help="frequencies in the band")
    re_.add_argument("--speed", type=float, default=None, metavar="KMH",
                     help="also the moving-load receptance at this speed (0, or 1-600 km/h), the "
                          "spectral engine's: the leading wheel's, averaged over a bay")
    re_.add_argument("--points", nargs="+", choices=("over-support", "mid-span"),
                     default=["over-support", "mid-span"], help="where on the rail")
    _add_set(re_)
    re_.add_argument("--json", metavar="FILE",
                     help="f (Hz) and per point magnitude (m/N) and phase (rad), resonances (Hz)")
    re_.add_argument("--plot", metavar="FILE.png", help="magnitude and phase, resonances marked")


def _receptance(args) -> int:
    import os
    _check_outputs(("--json", args.json, ()), ("--plot", args.plot, (".png", ".pdf", ".svg")))
    inputs = {os.path.realpath(p) for p in args.params}
    for option, path in (("--json", args.json), ("--plot", args.plot)):
        if path and os.path.realpath(path) in inputs:
            raise ParameterError(f"{option}: {path!r} is also a --params input; give the output "
                                 "another name")
    if args.slab_base is not None and args.track != "slab":
        raise ParameterError(f"--slab-base: applies to --track slab only, not {args.track}; "
                             "leave it out")
    fmin, fmax = args.freq
    if not (0.0 < fmin < fmax <= 20000.0):
        raise ParameterError(f"--freq: need 0 < FMIN < FMAX <= 20000 Hz, got {fmin:g} {fmax:g}")
    if not 2 <= args.n_freq <= 100000:
        raise ParameterError(f"--n-freq must be in [2, 100000], got {args.n_freq}")
    if args.speed is not None and not (args.speed == 0.0 or 1.0 <= args.speed <= 600.0):
        # the impulse runs start across a whole bay at 0.1 ms steps, so their length grows as
        # 1 / speed: at 1 km/h 32 runs of 24 000 steps (about 10 s), at 0.01 km/h 2 million
        raise ParameterError(f"--speed: must be 0 (at rest) or in [1, 600] km/h, got "
                             f"{args.speed:g}")
    from .analysis.receptance import point_receptance, with_moving_load
    kw = {k: v for k, v in (("n_sleepers", args.sleepers), ("n_modes", args.modes)) if v is not None}
    sc = Scenario(params=_params(args), track=args.track, slab_base=args.slab_base or "rigid",
                  rail=args.rail, duration=0.01, **kw)
    points = tuple(dict.fromkeys(p.replace("-", "_") for p in args.points))
    f = np.geomspace(fmin, fmax, args.n_freq)
    rec = point_receptance(sc, f, points)
    if args.speed is not None:
        from .engines.spectral import receptance as moving
        print(f"moving-load receptance at {args.speed:g} km/h: impulse runs of the window "
              f"(cached in {moving.cache_dir()}) ...", file=sys.stderr)
        sc_v = sc.replace(speed_kmh=args.speed)
        R = moving.track_receptance(sc_v, 2 * np.pi * fmax).at(2 * np.pi * f)
        rec = with_moving_load(rec, R[:, 0, 0], args.speed, moving.RECEPTANCE_POSITIONS
                               if args.speed > 0 else 1)
    r = rec.resonances

    def hz(v):
        return "none in the band" if v is None else f"{v:.1f} Hz"
    print(f"{args.track} track, {args.rail} rail, eta_r = {sc.params.eta_r:g}: full-track "
          f"resonance {hz(r['full_track'])}, pinned-pinned {hz(r['pinned_pinned'])} "
          f"(one simply supported span: {r['span_simply_supported']:.1f} Hz)")
    for w in rec.warnings:              # also in the JSON ("warnings", "outside_validity")
        print(f"warning: {w}", file=sys.stderr)
    writers = [(p, w) for p, w in ((args.json, rec.to_json), (args.plot, rec.plot)) if p]
    return _write_all(writers)


def _params_command(args) -> int:
    _check_outputs(("--export", args.export, (".toml",)), inputs=(("--params", args.params),))
    from .physics.paramfiles import export_toml, table
    loaded = _loaded(args)
    for w in loaded.warnings:
        print(f"warning: {w}", file=sys.stderr)
    if args.export:
        title = "; ".join(loaded.notes) or "Table 1 of the reference paper (paper-2020)"
        return _write_all([(args.export, lambda path: export_toml(path, loaded.params, title,
                                                                   loaded.sources))])
    for n in loaded.notes:
        print(f"# {n}")
    print(table(loaded.params, loaded.sources))
    return 0


def _compare(args) -> int:
    _check_outputs(("--json", args.json, ()), ("--plot", args.plot, (".png", ".pdf", ".svg")),
                   inputs=(("MEASURED", args.measured), ("RUN", args.run)))
    from .analysis import compare
    c = compare.compare(args.measured, args.run, args.signal, args.band, args.discard)
    print(compare.summary(c))
    for w in c["warnings"]:             # also in the JSON ("warnings")
        print(f"warning: {w}", file=sys.stderr)
    writers = [(p, w) for p, w in ((args.json, lambda path: compare.to_json(c, path)),
                                   (args.plot, lambda path: compare.plot(c, path))) if p]
    return _write_all(writers)


def _parse(argv):
    """Parse the command line; an unknown option gets the closest options of its command as a
    suggestion ("--sped: did you mean --speed?")."""
    import difflib
    ap = _parser()
    args, extra = ap.parse_known_args(argv)
    if extra:
        known = list(ap.subcommands[args.command]._option_string_actions)
        hints = []
        for word in extra:
            if word.startswith("-"):
                close = difflib.get_close_matches(word.split("=", 1)[0], known, n=2, cutoff=0.6)
                if close:
                    hints.append(f"{word}: did you mean {' or '.join(close)}?")
        ap.subcommands[args.command].error(
            f"unrecognized arguments: {' '.join(extra)}" + (f" ({'; '.join(hints)})" if hints else ""))
    return args


def main(argv=None) -> int:
    from .util.interrupt import restore
    restore()                           # loaded: Ctrl-C is a KeyboardInterrupt again, handled below
    args = _parse(argv)
    try:
        return {"simulate": _simulate, "modes": _modes, "irregularity": _irregularity,
                "params": _params_command, "compare": _compare, "cache": _cache,
                "animate": _animate, "receptance": _receptance}[args.command](args)
    except (ParameterError, SolverError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of stdout went away (e.g. `| head`): stop quietly, as Unix tools do; stdout
        # goes to /dev/null so that the interpreter's final flush does not raise again
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
