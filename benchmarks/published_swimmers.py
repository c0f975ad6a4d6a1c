"""Validation of the water model against measured swimmers, with and without the reactive term.

Each swimmer is a published midline recording of a freely swimming animal: its own measured
body wave is prescribed to a chain of rigid links with the animal's length, width profile
and segmentation, and the simulated forward speed and lateral head / tail amplitudes are
compared with the ones measured in the same recording. Water: `salamuscle.model.water.Water`
with the reactive (Lighthill) tail-tip force off (``reactive=0``) and on (``reactive=1``),
for the default coefficients and for the variants in `VARIANTS` (body depth and drag
coefficients nobody measured for these animals). docs/water-validation.md explains the
method, the sources and the result.

Sources (the numbers below were derived from them by `derive_kinematics`; `--data` re-derives
them and prints the difference):

- sea lamprey (*Petromyzon marinus*): dataset ``lampreydata`` of the R package fishmechr
  1.0.3 (E. D. Tytell, O. H. Hawkins; CC BY 4.0; https://github.com/tytell/fishmechr,
  ``data/lampreydata.rda``): 20 evenly spaced midline points (mm) at 50 frames/s;
  width profile ``fishwidth$ammowidth`` (ventral-view width of an ammocoete, in BL).
- rock prickleback (*Xiphister mucosus*): dataset ``xmucosusdata`` of the same package
  (SLEAP keypoints Snout, BP1-BP6, Tail, in pixels; 60 frames/s as its vignette
  ``prickleback_swimming`` sets ``t = frame_idx / 60``); width ``fishwidth$eelwidth``, the
  profile that vignette uses for this fish.

    python benchmarks/published_swimmers.py [--quick] [--data DIR] [--figure PATH]

``--quick`` runs the default water only; ``--data DIR`` re-derives the kinematics from
``DIR/lampreydata.csv`` (columns t, frame, point, mxmm, mymm) and ``DIR/xmucosusdata.csv``
(columns frame_idx, Snout.x, Snout.y, ..., Tail.y), e.g. written from R with
``write.csv(fishmechr::lampreydata, "lampreydata.csv", row.names = FALSE)``;
``--figure PATH`` draws the measured and simulated amplitude envelopes.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from salamuscle.model.morphology import Module, Robot, Tail
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.water import WATER_DENSITY, Water
from salamuscle.model.wave import JointWave
from salamuscle.simulate import simulate

CYCLES = 14  # simulated tail beats; the last MEASURE_CYCLES are measured
MEASURE_CYCLES = 6
TRAILING_PLATE = 0.02  # length of the stiff plate that marks the trailing edge, in BL
TRAILING_STIFFNESS = 1.0  # N*m/rad: keeps that plate in line with the last body link
GOOD_FIT = 0.5  # share of a joint angle's variance its fitted sine must explain


@dataclass(frozen=True)
class Swimmer:
    """A measured swimmer: body, prescribed joint wave and what was measured.

    Lengths in body lengths (BL) unless named ``_m``. ``segments``: link lengths (BL, head
    first); ``width``: mean body width of each link (BL); ``amplitude``/``phase``: the joint
    wave theta_j = A_j sin(2 pi f t - Phi_j) (rad) between consecutive links; ``speed``:
    measured forward speed of the centroid of the tracked points (BL/s); ``envelope``:
    measured lateral amplitude (half peak-to-peak of the first harmonic, BL) of each tracked
    point, snout first; ``cycles``: tail beats in the recording.
    ``length_m``: the animal's length (m), None where the recording is not calibrated.
    """

    name: str
    source: str
    length_m: float | None
    frequency: float
    speed: float
    envelope: tuple[float, ...]
    segments: tuple[float, ...]
    width: tuple[float, ...]
    amplitude: tuple[float, ...]
    phase: tuple[float, ...]
    cycles: float

    @property
    def head(self) -> float:
        """Measured lateral amplitude of the snout (BL)."""
        return self.envelope[0]

    @property
    def tail(self) -> float:
        """Measured lateral amplitude of the tail tip (BL)."""
        return self.envelope[-1]


@dataclass(frozen=True)
class Variant:
    """Water coefficients and body depth tried for a swimmer.

    ``depth``: body depth over width (1: round section); ``normal_drag``, ``tangential_drag``:
    C_n, C_t of the body links (None keeps `Water`'s default); ``edge``: depth of the
    trailing edge, where the reactive force acts: ``"deepest"`` (that of the deepest link, as
    for a tail fin as deep as the body) or ``"tapered"`` (that of the last link).
    """

    label: str
    depth: float = 1.0
    normal_drag: float | None = None
    tangential_drag: float | None = None
    edge: str = "deepest"


VARIANTS = (
    Variant("defaults, round"),
    Variant("defaults, round, tapered edge", edge="tapered"),
    Variant("defaults, depth 2w", depth=2.0),
    Variant("C_t 0.03, round", tangential_drag=0.03),
    Variant("C_t 0.03, depth 2w", depth=2.0, tangential_drag=0.03),
    Variant("C_n 1.2 C_t 0.03, round", normal_drag=1.2, tangential_drag=0.03),
    Variant("C_n 1.2 C_t 0.03, depth 2w", depth=2.0, normal_drag=1.2, tangential_drag=0.03),
)

# --- the measured swimmers (derive_kinematics on the published data; see --data) ---------
# fmt: off

LAMPREY = Swimmer(
    name="sea lamprey",
    source="fishmechr lampreydata (Tytell)",
    length_m=0.15376,
    frequency=3.8375,
    speed=1.7595,
    envelope=(
        0.0153, 0.0106, 0.0090, 0.0096, 0.0157, 0.0246, 0.0345, 0.0427, 0.0494, 0.0565, 0.0631,
        0.0673, 0.0685, 0.0668, 0.0638, 0.0601, 0.0607, 0.0637, 0.0692, 0.0792,
    ),
    segments=(1 / 19,) * 19,
    width=(
        0.01645, 0.01735, 0.01800, 0.01825, 0.01840, 0.01855, 0.01835, 0.01780, 0.01720, 0.01640,
        0.01540, 0.01435, 0.01325, 0.01195, 0.01048, 0.00899, 0.00710, 0.00484, 0.00191,
    ),
    amplitude=(
        0.0225, 0.0450, 0.0815, 0.1544, 0.2222, 0.2730, 0.2680, 0.2559, 0.2639, 0.2879, 0.2972,
        0.3132, 0.3228, 0.3470, 0.2759, 0.3204, 0.3151, 0.3003,
    ),
    phase=(
        0.0000, 0.8037, 1.5355, 2.4888, 3.2244, 4.0530, 4.7717, 5.2589, 5.8855, 6.4715, 6.9640,
        7.4491, 7.9440, 8.5729, 9.0606, 9.4743, 9.9198, 10.1696,
    ),
    cycles=5.91,
)

PRICKLEBACK = Swimmer(
    name="rock prickleback",
    source="fishmechr xmucosusdata (Tytell)",
    length_m=None,
    frequency=0.4480,
    speed=0.2105,
    envelope=(0.0308, 0.0276, 0.0349, 0.0491, 0.0602, 0.0776, 0.1010, 0.1417),
    segments=(0.1950, 0.1346, 0.1549, 0.1420, 0.1210, 0.1171, 0.1353),
    width=(0.03831, 0.03931, 0.03951, 0.03616, 0.03178, 0.02596, 0.01465),
    amplitude=(0.1301, 0.2075, 0.3446, 0.4321, 0.5390, 0.7290),
    phase=(0.0000, 1.3328, 2.2099, 3.0797, 3.9922, 4.8583),
    cycles=5.30,
)

SWIMMERS = (LAMPREY, PRICKLEBACK)
NOMINAL_LENGTH = 0.15  # m: the size given to a swimmer whose recording has no scale

# fishmechr `fishwidth`: width (BL) at 20 evenly spaced stations from snout to tail tip.
AMMOCOETE_WIDTH = (
    0.0160, 0.0169, 0.0178, 0.0182, 0.0183, 0.0185, 0.0186, 0.0181, 0.0175, 0.0169, 0.0159, 0.0149,
    0.0138, 0.0127, 0.0112, 0.00977, 0.00823, 0.00597, 0.00371, 0.0000875,
)
EEL_WIDTH = (
    0.0181, 0.0394, 0.0501, 0.0356, 0.0380, 0.0397, 0.0403, 0.0397, 0.0398, 0.0386, 0.0367, 0.0358,
    0.0339, 0.0322, 0.0295, 0.0264, 0.0246, 0.0217, 0.0139, 0.0,
)
# fmt: on


# --- kinematics from midlines --------------------------------------------------------------


def harmonic_fit(
    time_s: np.ndarray, signal: np.ndarray, frequency: float
) -> tuple[float, float, float]:
    """Fit signal(t) ~ A sin(2 pi f t - Phi) + a quadratic trend (the slow turning and
    drifting of a free swimmer); returns A, Phi (rad) and the share of the detrended
    variance the sine explains."""
    span = time_s.max() - time_s.min()
    tn = (time_s - time_s.mean()) / span
    w = 2 * math.pi * frequency
    basis = np.column_stack([np.cos(w * time_s), np.sin(w * time_s), np.ones_like(tn), tn, tn**2])
    coef, *_ = np.linalg.lstsq(basis, signal, rcond=None)
    trend = basis[:, 2:] @ coef[2:]
    residual = signal - basis @ coef
    detrended = ((signal - trend) ** 2).sum()
    explained = 1.0 - (residual**2).sum() / detrended if detrended > 0 else 0.0
    return math.hypot(coef[0], coef[1]), math.atan2(-coef[0], coef[1]), explained


def lateral_amplitudes(
    time_s: np.ndarray, xy: np.ndarray, frequency: float
) -> tuple[float, np.ndarray]:
    """Forward speed (units/s) of the centroid of the points and the lateral amplitude of
    every point (half peak-to-peak of its first harmonic), across the mean path.

    ``xy``: (T, n_points, 2).
    """
    centre = xy.mean(axis=1)
    vx = np.polyfit(time_s, centre[:, 0], 1)[0]
    vy = np.polyfit(time_s, centre[:, 1], 1)[0]
    speed = math.hypot(vx, vy)
    normal = np.array([-vy, vx]) / speed
    lateral = xy @ normal
    amps = np.array([harmonic_fit(time_s, lateral[:, i], frequency)[0] for i in range(xy.shape[1])])
    return speed, amps


def derive_kinematics(
    time_s: np.ndarray, x: np.ndarray, y: np.ndarray, f_range: tuple[float, float]
) -> dict[str, np.ndarray | float]:
    """Body wave, speed and lateral amplitudes of a tracked midline (x, y: (T, n_points)).

    Joint angles are the turns between consecutive tracked segments; the frequency is the
    one whose sines (plus a quadratic trend per joint) fit all joint angles best, scanned
    over ``f_range`` (Hz); each joint's amplitude and phase are its fitted sine's. The joints
    ahead of the first one whose sine explains at least `GOOD_FIT` of its variance (near the
    head, where the bending is within the tracking noise) keep their amplitude but take the
    phase of a straight line through the five joints from that one. Lengths come out in BL.
    """
    seg = np.hypot(np.diff(x, axis=1), np.diff(y, axis=1))
    length = float(seg.sum(axis=1).mean())
    angle = np.unwrap(np.arctan2(np.diff(y, axis=1), np.diff(x, axis=1)), axis=0)
    joint = np.angle(np.exp(1j * np.diff(angle, axis=1)))

    def misfit(f: float) -> float:
        out = 0.0
        for j in range(joint.shape[1]):
            explained = harmonic_fit(time_s, joint[:, j], f)[2]
            out += (1 - explained) * joint[:, j].var()
        return out

    grid = np.linspace(*f_range, 141)
    coarse = float(grid[int(np.argmin([misfit(f) for f in grid]))])
    step = grid[1] - grid[0]
    fine = np.linspace(coarse - step, coarse + step, 41)
    frequency = float(fine[int(np.argmin([misfit(f) for f in fine]))])
    fits = [harmonic_fit(time_s, joint[:, j], frequency) for j in range(joint.shape[1])]
    amplitude = np.array([a for a, _, _ in fits])
    phase = np.unwrap(np.array([p for _, p, _ in fits]))
    good = np.array([e >= GOOD_FIT for _, _, e in fits])
    first_good = int(np.argmax(good))
    ref = np.arange(first_good, min(first_good + 5, len(phase)))
    line = np.polyfit(ref, phase[ref], 1)
    bad = ~good
    bad[first_good:] = False
    phase[bad] = np.polyval(line, np.flatnonzero(bad))
    phase -= phase[0]
    speed, amps = lateral_amplitudes(time_s, np.stack([x, y], axis=-1), frequency)
    return {
        "length": length,
        "segments": seg.mean(axis=0) / seg.mean(axis=0).sum(),
        "frequency": frequency,
        "speed": speed / length,
        "envelope": amps / length,
        "amplitude": amplitude,
        "phase": phase,
        "explained": np.array([e for _, _, e in fits]),
        "cycles": (time_s[-1] - time_s[0]) * frequency,
    }


def _segment_widths(width_table: tuple[float, ...], segments: np.ndarray) -> np.ndarray:
    """Mean of a width table (BL, evenly spaced stations) over each segment (BL)."""
    stations = np.linspace(0.0, 1.0, len(width_table))
    edges = np.concatenate([[0.0], np.cumsum(segments)])
    fine = np.linspace(0.0, 1.0, 2001)
    wf = np.interp(fine, stations, width_table)
    return np.array([wf[(fine >= a) & (fine <= b)].mean() for a, b in itertools.pairwise(edges)])


def derive_from_files(folder: Path) -> dict[str, dict]:
    """`derive_kinematics` on the two fishmechr datasets exported as CSV to ``folder``."""
    import pandas as pd

    out = {}
    lam = pd.read_csv(folder / "lampreydata.csv").sort_values(["frame", "point"])
    x = lam.pivot(index="frame", columns="point", values="mxmm").to_numpy()
    y = lam.pivot(index="frame", columns="point", values="mymm").to_numpy()
    t = lam.groupby("frame")["t"].first().to_numpy()
    ok = ~np.isnan(x).any(axis=1) & ~np.isnan(y).any(axis=1)
    d = derive_kinematics(t[ok], x[ok], y[ok], (1.0, 8.0))
    d["width"] = _segment_widths(AMMOCOETE_WIDTH, d["segments"])
    d["length_m"] = d["length"] / 1000.0
    out["sea lamprey"] = d
    pb = pd.read_csv(folder / "xmucosusdata.csv").sort_values("frame_idx")
    names = ("Snout", "BP1", "BP2", "BP3", "BP4", "BP5", "BP6", "Tail")
    x = pb[[f"{n}.x" for n in names]].to_numpy(float)
    y = pb[[f"{n}.y" for n in names]].to_numpy(float)
    t = pb["frame_idx"].to_numpy(float) / 60.0
    d = derive_kinematics(t, x, y, (0.2, 3.0))
    d["width"] = _segment_widths(EEL_WIDTH, d["segments"])
    out["rock prickleback"] = d
    return out


# --- the simulated swimmer -----------------------------------------------------------------


def build_robot(swimmer: Swimmer, depth: float, edge: str = "deepest") -> Robot:
    """The swimmer as a chain: one link per tracked segment (head first), each a box of the
    segment's length, its mean width, a depth of ``depth`` x width and the mass of an
    elliptic section of that width and depth at the density of water (neutral buoyancy).
    A short stiff tail plate marks the trailing edge, where the reactive force acts (the
    body's last link keeps its prescribed motion); it is as deep as the deepest link, or as
    the last one for ``edge="tapered"``."""
    length = swimmer.length_m or NOMINAL_LENGTH
    modules = []
    for i, (ds, w) in enumerate(zip(swimmer.segments, swimmer.width, strict=True)):
        seg, width = ds * length, max(w, 1e-4) * length
        height = depth * width
        mass = WATER_DENSITY * math.pi * width * height / 4 * seg
        modules.append(Module("head" if i == 0 else "body", seg, width, height, mass))
    if edge not in ("deepest", "tapered"):
        raise ValueError(f"edge must be 'deepest' or 'tapered', got {edge!r}")
    edge_height = max(m.height for m in modules) if edge == "deepest" else modules[-1].height
    plate_length = TRAILING_PLATE * length
    thickness = 0.001 * length / NOMINAL_LENGTH
    plate = Module(
        "tail",
        plate_length,
        thickness,
        edge_height,
        WATER_DENSITY * plate_length * edge_height * thickness,
    )
    tail = Tail((plate,), (TRAILING_STIFFNESS * (length / NOMINAL_LENGTH) ** 5,))
    return Robot(swimmer.name, tuple(modules), tail, reference_length=length)


def make_water(variant: Variant, reactive: float) -> Water:
    """`Water` with the variant's body coefficients (head and body links) and ``reactive``."""
    options: dict[str, float] = {"reactive": reactive}
    for kind in ("head", "body"):
        if variant.normal_drag is not None:
            options[f"{kind}_normal_drag"] = variant.normal_drag
        if variant.tangential_drag is not None:
            options[f"{kind}_tangential_drag"] = variant.tangential_drag
    return Water().with_options(**options)


@dataclass(frozen=True)
class SwimResult:
    """Simulated forward speed (BL/s; ``drift``: its change from the previous window, 1),
    lateral amplitudes of snout and tail tip (BL) and the envelope along the body (BL)."""

    speed: float
    drift: float
    head: float
    tail: float
    envelope: np.ndarray


def swim(swimmer: Swimmer, variant: Variant, reactive: float, cycles: int) -> SwimResult:
    """Prescribe the swimmer's joint wave for ``cycles`` beats and measure the last
    `MEASURE_CYCLES` as the recording was measured (centroid speed, first harmonics)."""
    robot = build_robot(swimmer, variant.depth, variant.edge)
    f = swimmer.frequency
    wave = JointWave(np.array(swimmer.amplitude), np.array(swimmer.phase), f)
    traj = simulate(
        robot,
        MuscleParameters.uniform(robot.n_joints),
        duration=cycles / f,
        mode="prescribed",
        wave=wave,
        water=make_water(variant, reactive),
        record_muscles=False,
        energy_model=None,
    )
    if not traj.ok[0]:
        raise RuntimeError(f"{swimmer.name} ({variant.label}, reactive {reactive}) diverged")
    t = traj.time
    body = traj.points[0][:, :-1]  # snout .. body tail tip (the trailing plate left out)
    length = robot.reference_length
    last = t >= t[-1] - MEASURE_CYCLES / f
    before = (t >= t[-1] - 2 * MEASURE_CYCLES / f) & ~last
    speed, amps = lateral_amplitudes(t[last], body[last], f)
    earlier, _ = lateral_amplitudes(t[before], body[before], f)
    return SwimResult(
        speed / length, speed / earlier - 1.0, amps[0] / length, amps[-1] / length, amps / length
    )


# --- output --------------------------------------------------------------------------------


def _row(swimmer: Swimmer, variant: Variant, off: SwimResult, on: SwimResult) -> str:
    """One table line: measured values, both simulated speeds, their ratios to the measured
    speed, which setting is closer (``tie`` within 1 %), and the lateral amplitudes."""
    ms = f"{swimmer.speed * swimmer.length_m:.3f}" if swimmer.length_m else "n/a"
    r0, r1 = off.speed / swimmer.speed, on.speed / swimmer.speed
    e0, e1 = abs(math.log(r0)), abs(math.log(r1))
    closer = "tie" if abs(e0 - e1) < 0.01 else ("0" if e0 < e1 else "1")
    return (
        f"| {swimmer.name} | {swimmer.source} | {swimmer.frequency:.2f} | "
        f"{swimmer.speed:.3f} | {ms} | {variant.label} | {off.speed:.3f} | {on.speed:.3f} | "
        f"{r0:.2f} | {r1:.2f} | {closer} | "
        f"{swimmer.head:.3f} / {off.head:.3f} / {on.head:.3f} | "
        f"{swimmer.tail:.3f} / {off.tail:.3f} / {on.tail:.3f} |"
    )


def _summary(results: dict, variants: tuple[Variant, ...]) -> list[str]:
    """Per water variant: the mean over swimmers of |ln(simulated / measured speed)| for
    reactive 0 and 1, written as a percentage error (exp(mean) - 1)."""
    lines = ["| water, body | mean speed error reactive 0 | reactive 1 |", "|---|---|---|"]
    for v in variants:
        err = []
        for k in (0, 1):
            logs = [abs(math.log(results[(s.name, v.label)][k].speed / s.speed)) for s in SWIMMERS]
            err.append(100 * (math.exp(sum(logs) / len(logs)) - 1))
        lines.append(f"| {v.label} | {err[0]:.0f} % | {err[1]:.0f} % |")
    return lines


def print_derivation(folder: Path) -> None:
    """Re-derive the swimmers from the published data and print them beside `SWIMMERS`."""
    derived = derive_from_files(folder)
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    for s in SWIMMERS:
        d = derived[s.name]
        print(f"## {s.name}: derived from {folder}")
        for key in ("frequency", "speed", "cycles"):
            print(f"  {key}: derived {d[key]:.4f}, embedded {getattr(s, key):.4f}")
        for key in ("segments", "width", "amplitude", "phase", "envelope"):
            diff = np.max(np.abs(np.asarray(d[key]) - np.asarray(getattr(s, key))))
            print(f"  {key}: {np.asarray(d[key])} (max difference {diff:.1e})")
        print(f"  explained share per joint: {d['explained']}")
        if "length_m" in d:
            print(f"  length: {d['length_m']:.5f} m, embedded {s.length_m}")


def draw(results: dict, path: Path) -> None:
    """Measured and simulated lateral amplitude envelopes, default water (PNG at ``path``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(SWIMMERS), figsize=(10, 3.4))
    for ax, s in zip(axes, SWIMMERS, strict=True):
        edges = np.concatenate([[0.0], np.cumsum(s.segments)])
        off, on = results[(s.name, VARIANTS[0].label)]
        ax.plot(edges, s.envelope, "ko", label="measured")
        ax.plot(edges, off.envelope, "C0-", label="simulated, reactive 0")
        ax.plot(edges, on.envelope, "C3--", label="simulated, reactive 1")
        ax.set(title=s.name, xlabel="position along the body (BL)", ylabel="lateral amplitude (BL)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="default water only")
    parser.add_argument("--data", type=Path, help="folder with the fishmechr data as CSV")
    parser.add_argument("--figure", type=Path, help="write the envelope figure here (PNG)")
    args = parser.parse_args()
    if args.data:
        print_derivation(args.data)
    variants = VARIANTS[:1] if args.quick else VARIANTS
    cycles = CYCLES
    start = time.perf_counter()
    results = {}
    for s in SWIMMERS:
        for v in variants:
            results[(s.name, v.label)] = (swim(s, v, 0.0, cycles), swim(s, v, 1.0, cycles))
    print(
        "| swimmer | source | f (Hz) | measured U (BL/s) | measured U (m/s) | water, body | "
        "sim U reactive 0 (BL/s) | sim U reactive 1 (BL/s) | ratio 0 | ratio 1 | closer | "
        "head amplitude (BL) measured / 0 / 1 | tail amplitude (BL) measured / 0 / 1 |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for s in SWIMMERS:
        for v in variants:
            print(_row(s, v, *results[(s.name, v.label)]))
    print()
    print("\n".join(_summary(results, variants)))
    drift = max(abs(r.drift) for pair in results.values() for r in pair)
    print(
        f"\nspeeds over the last {MEASURE_CYCLES} of {cycles} beats; largest change from the "
        f"{MEASURE_CYCLES} before: {100 * drift:.2f} %; wall time "
        f"{time.perf_counter() - start:.1f} s"
    )
    if args.figure:
        draw(results, args.figure)


if __name__ == "__main__":
    main()
