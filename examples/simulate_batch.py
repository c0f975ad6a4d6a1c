"""Simulate a batch of muscle parameter sets in one call, analyse them all, and plot how
the swimming depends on the muscles' maximal force.

    python examples/simulate_batch.py [OUT]      (default OUT: example-output/simulate_batch)

Writes OUT/batch.csv (one row per set) and OUT/batch.png.
"""

import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import salamuscle

out = Path(sys.argv[1] if len(sys.argv) > 1 else "example-output/simulate_batch")
out.mkdir(parents=True, exist_ok=True)

robot = salamuscle.preset("salamander")  # 9 modules and the plastic tail
f_max = np.linspace(10.0, 60.0, 16)  # N, one parameter set per value, on every joint
params = salamuscle.MuscleParameters(
    f_max=np.repeat(f_max[:, None], robot.n_joints, axis=1),
    l_opt=np.full((16, robot.n_joints), 0.090),
    r=np.full((16, robot.n_joints), 0.095),
    time_lag=np.zeros(16),
)
# All 16 sets swim in one compiled call, on the reconstructed EMG at 1 Hz.
trajectory = salamuscle.simulate(robot, params, duration=6.0)
analyses = salamuscle.analyse(trajectory, target=salamuscle.thesis_target(), transient=3.0)

table = analyses.table()
table.insert(0, "f_max_n", f_max)
table.to_csv(out / "batch.csv")
print(table[["f_max_n", "error", "speed_bl_per_s", "efficiency", "amplitude_8_rad"]].round(3))

fig = Figure(figsize=(10, 4), layout="constrained")
speed, angles = fig.subplots(1, 2)
speed.plot(f_max, table["speed_bl_per_s"], "o-", label="speed U")
speed.plot(f_max, table["wave_speed_bl_per_s"], "s--", label="body wave V")
speed.set(xlabel="F_max (N)", ylabel="BL/s", title="Speed against muscle force")
speed.legend()
for p in (0, 7, 15):
    one = trajectory.select(p)
    angles.plot(one.time, one.actuated_angles[0, :, 7], label=f"F_max {f_max[p]:.0f} N")
angles.set(xlabel="time (s)", ylabel="joint 8 angle (rad)", title="The last actuated joint")
angles.legend()
fig.savefig(out / "batch.png", dpi=100)
print(f"wrote {out / 'batch.csv'} and {out / 'batch.png'}")
