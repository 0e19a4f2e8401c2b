"""Side-view animation of a run from its saved histories (``mbs simulate --output run.npz``).

Any time-domain engine's .npz works: the bodies' bounce and pitch (``*_z_disp``,
``*_pitch_disp``, from the static equilibrium), the rail deflection under the wheels
(``rail{i}_deflection``) and the run's inputs (for the geometry). Displacements and rotations are
drawn multiplied by one stated factor. The rail is drawn through its deflection under the four
wheels (its change since t = 0, cubic between the wheels, fading to zero over 3 m beyond the
outer ones): the file keeps the rail only under the wheels.
"""
from __future__ import annotations

import json
import sys

import numpy as np

from ..util.errors import ParameterError
from ..physics.parameters import Parameters
from ..physics.vehicle import (DRAWING_HEIGHTS, body_kind, body_positions, connectors,
                               coords as full_coords)
from .runfile import read_run

TARGET_DRAWN_M = 0.25     # the default factor draws the largest displacement this large
RAIL_FADE_M = 3.0


def _nice(x: float) -> float:
    """x rounded down to 1, 2 or 5 times a power of ten."""
    e = 10.0 ** np.floor(np.log10(x))
    return max(m for m in (1.0, 2.0, 5.0) if m * e <= x) * e


def load(path):
    """(t, signals dict, Parameters) of a saved run; one clear error for any other file."""
    t, sig, extra = read_run(path, "animate", min_samples=2)
    missing = sorted({"carbody_z_disp", "carbody_pitch_disp"} - set(sig))
    if missing:
        raise ParameterError(f"animate: {path}: missing {missing}; save the run with 'simulate "
                             "--output FILE.npz'")
    params = Parameters()
    if "inputs_json" in extra:
        try:
            params = Parameters(**json.loads(str(extra["inputs_json"]))["inputs"]["params"])
        except ParameterError as exc:
            raise ParameterError(f"animate: {path}: its inputs_json holds {exc}") from None
        except (ValueError, KeyError, TypeError) as exc:
            raise ParameterError(f"animate: {path}: its inputs_json is not the record of a run "
                                 f"({type(exc).__name__}: {exc})") from None
    return t, sig, params


MAX_FRAMES = 2000          # frames animate draws unless asked for more (100 s of video at 20 fps)


def animate(npz, out, exaggeration: float | None = None, fps: int = 20, slowdown: float = 10.0,
            start: float = 0.0, length: float = 1.0, max_frames: int = MAX_FRAMES) -> float:
    """Write the animation (.gif with Pillow, .mp4 with ffmpeg). Returns the factor used. The
    frame count (length x slowdown x fps) is stated first on stderr with the time it will take
    (one frame drawn and timed); more than ``max_frames`` is refused before any drawing."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    t, sig, p = load(npz)
    if not (fps >= 1 and slowdown > 0 and length > 0):
        raise ParameterError("fps must be >= 1, slowdown and length > 0")
    if not t[0] <= start < t[-1]:
        raise ParameterError(f"start must lie in [{t[0]:g}, {t[-1]:g}) s, got {start}")
    if start + length > t[-1] * (1 + 1e-12):
        print(f"warning: --length {length:g} s from --start {start:g} s runs past the end of the "
              f"run ({t[-1]:g} s): animating the {t[-1] - start:g} s there are", file=sys.stderr)
        length = t[-1] - start
    n_frames = max(2, int(round(length * slowdown * fps)))
    if n_frames > max_frames:
        raise ParameterError(
            f"--length {length:g} s x --slowdown {slowdown:g} x --fps {fps} is {n_frames} frames "
            f"({n_frames / fps:.0f} s of video), more than --max-frames {max_frames}: shorten "
            "--length, lower --slowdown or --fps, or raise --max-frames")
    times = np.linspace(start, start + length, n_frames)
    idx = np.searchsorted(t, times).clip(0, t.size - 1)

    xb = body_positions(p, rotors=True)
    names = [b for b in xb if f"{b}_z_disp" in sig]
    z = {b: sig[f"{b}_z_disp"] for b in names}
    pitch = {b: sig.get(f"{b}_pitch_disp", np.zeros_like(t)) for b in names}
    rail = [sig[f"rail{i}_deflection"] - sig[f"rail{i}_deflection"][0] for i in range(1, 5)
            if f"rail{i}_deflection" in sig]
    if exaggeration is None:
        largest = max([np.abs(z[b][idx]).max() for b in names]
                      + [np.abs(r[idx]).max() for r in rail] + [1e-9])
        exaggeration = _nice(TARGET_DRAWN_M / largest)
    F = float(exaggeration)
    if not np.isfinite(F) or F <= 0:
        raise ParameterError(f"exaggeration must be a positive number, got {exaggeration}")

    view = SideView(p, names)

    def draw(frame):
        k = idx[frame]
        yw = np.array([-F * r[k] for r in rail]) if rail else None
        return view.draw({b: z[b][k] for b in names}, {b: pitch[b][k] for b in names}, F, yw,
                         f"t = {t[k]:6.3f} s   displacements x {F:g}   "
                         f"(playback {slowdown:g} x slower than real time)")
    fig = view.fig
    import time
    begin = time.perf_counter()
    draw(0)
    fig.canvas.draw()
    per_frame = time.perf_counter() - begin
    print(f"animating {n_frames} frames ({n_frames / fps:.1f} s of video at {fps} frames/s), "
          f"about {per_frame * n_frames:.0f} s to draw ({per_frame * 1e3:.0f} ms a frame)",
          file=sys.stderr)

    anim = animation.FuncAnimation(fig, draw, frames=n_frames, blit=False)
    out = str(out)
    if out.endswith(".mp4"):
        if not animation.writers.is_available("ffmpeg"):
            plt.close(fig)
            raise ParameterError("--out .mp4 needs ffmpeg on the PATH; write a .gif instead")
        writer = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    import os
    tmp = f"{out}.part{os.path.splitext(out)[1]}"
    try:
        anim.save(tmp, writer=writer)
        os.replace(tmp, out)               # atomic: a half-written file never has the name
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.remove(tmp)
    return F


class SideView:
    """The vehicle's side view on one matplotlib figure (1350 x 324 px): car body, frames,
    motors, wheelsets, the suspension elements between their attachment points and the rail
    under the wheels; ``draw`` places the bodies for one state. Used by the animation and by the
    environment's ``rgb_array`` render."""

    COLORS = {"carbody": "#8cb3e6", "frame": "#e69a4d", "motor": "#4dbf66", "rotor": "#cc3333"}
    # the connectors drawn as springs: those between two bodies (not a car body bending mode's
    # own spring), and not the magnetic pull, which is no element of the machine
    DRAWN = ("secondary", "primary", "km1", "km2", "kmb", "rotor_bearing", "coupling")

    def __init__(self, p: Parameters, names):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib import patches
        self.p, self.names, self.xb = p, list(names), body_positions(p, rotors=True)
        size = {"carbody": (p.Lcar, 1.2), "frame": (2 * p.Lt + 0.8, 0.25), "motor": (0.7, 0.45),
                "rotor": (2 * p.Lbr, 2 * p.Rr)}     # a separate rotor, drawn inside its stator
        # the motors (0.7 m) are about 35 px long
        self.fig, ax = plt.subplots(figsize=(15, 3.6), dpi=90)
        self.ax = ax
        self.fig.subplots_adjust(left=0.02, right=0.84, top=0.88, bottom=0.17)
        ax.set_xlim(-p.Lcar / 2 - 2, p.Lcar / 2 + 2)
        ax.set_ylim(-0.6, self.height("carbody") + 1.0)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m, direction of travel to the right)")
        ax.set_yticks([])
        self.boxes, self.wheels = {}, {}
        for b in self.names:
            kind = body_kind(b)
            if kind == "wheelset":          # light and below the motors, which hang beside them
                self.wheels[b] = ax.add_patch(patches.Circle((self.xb[b], self.height(b)), p.R,
                                                             fc="#c8c8c8", ec="k", zorder=1))
            else:
                w, h = size[kind]
                self.boxes[b] = ax.add_patch(patches.Rectangle(
                    (-w / 2, -h / 2), w, h, fc=self.COLORS[kind], ec="k", alpha=0.9,
                    zorder={"motor": 3, "rotor": 3.5}.get(kind, 2)))
        self.springs = []
        rotor = "rotor1" in self.names              # separate rotors: their bearings, no Kmb
        for con in connectors(p, full_coords(0, "separate" if rotor else "lumped")):
            if con.kind not in self.DRAWN:
                continue
            (u, xu), (lo, xl) = con.ends
            if u in self.names and lo in self.names:
                self.springs.append((u, xu, lo, xl, ax.plot([], [], "k-", lw=1.0, zorder=4)[0]))
        self.x_rail = np.linspace(-p.Lcar / 2 - 2, p.Lcar / 2 + 2, 300)
        self.x_wheels = np.array([self.xb[f"wheelset{i}"] for i in range(1, 5)])
        self.rail_line, = ax.plot([], [], color="0.2", lw=2)
        self.title = ax.set_title("")
        ax.legend(handles=[patches.Patch(fc=self.COLORS["carbody"], ec="k", label="car body"),
                           patches.Patch(fc=self.COLORS["frame"], ec="k", label="bogie frames"),
                           patches.Patch(fc=self.COLORS["motor"], ec="k", label="traction motors"),
                           patches.Patch(fc="#c8c8c8", ec="k", label="wheelsets"),
                           plt.Line2D([], [], color="k", lw=1.0, label="suspension elements"),
                           plt.Line2D([], [], color="0.2", lw=2, label="rail (under the wheels)")],
                  loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, frameon=False)

    def height(self, body: str) -> float:
        return DRAWING_HEIGHTS[body_kind(body)] + self.p.R

    def draw(self, z: dict, pitch: dict, F: float, rail_y=None, title: str = ""):
        """Place the bodies for displacements z (m, down) and pitches (rad) drawn F times;
        rail_y: the drawn rail heights under the four wheels (None: the unloaded rail)."""
        from matplotlib import transforms
        ax = self.ax

        def point_y(body, x):
            return self.height(body) - F * (z[body] - x * pitch[body])
        for b, patch in self.boxes.items():
            tr = (transforms.Affine2D().rotate(F * pitch[b])
                  .translate(self.xb[b], self.height(b) - F * z[b]))
            patch.set_transform(tr + ax.transData)
        for b, patch in self.wheels.items():
            patch.center = (self.xb[b], self.height(b) - F * z[b])
        for u, xu, lo, xl, line in self.springs:
            line.set_data([self.xb[u] + xu, self.xb[lo] + xl], [point_y(u, xu), point_y(lo, xl)])
        if rail_y is not None:
            self.rail_line.set_data(self.x_rail, _rail_curve(self.x_rail, self.x_wheels, rail_y))
        else:
            self.rail_line.set_data(self.x_rail, np.zeros_like(self.x_rail))
        self.title.set_text(title)
        return (list(self.boxes.values()) + list(self.wheels.values())
                + [s[-1] for s in self.springs] + [self.rail_line, self.title])

    def rgb(self) -> np.ndarray:
        """The figure as an (H, W, 3) uint8 array."""
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        import matplotlib.pyplot as plt
        plt.close(self.fig)


def _rail_curve(x, xw, yw):
    """A smooth line through the wheels' rail deflections, fading to zero beyond them."""
    from scipy.interpolate import CubicSpline
    order = np.argsort(xw)
    xs = np.concatenate([[xw[order][0] - RAIL_FADE_M], xw[order], [xw[order][-1] + RAIL_FADE_M]])
    ys = np.concatenate([[0.0], yw[order], [0.0]])
    y = CubicSpline(xs, ys, bc_type="clamped")(np.clip(x, xs[0], xs[-1]))
    return np.where((x < xs[0]) | (x > xs[-1]), 0.0, y)
