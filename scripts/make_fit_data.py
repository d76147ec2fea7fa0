"""Regenerate the data of the worked fits in configs/fit/ (fixed seeds; prints what it made).

filament-photo.csv / filament-data.yaml: the filament of configs/fit/filament.yaml solved at
its true stiffness EI = 5e-3 N m^2, 25 points of the centre line without arc length with
Gaussian noise of 0.5 mm on each coordinate, and the tip position with 0.25 mm.
hook-target.csv: a geometric hook (straight for 0.4, then an arc of radius 0.2 bending
toward +x), 31 points at known arc length, no noise.
"""

from pathlib import Path

import numpy as np

import rodopt

HERE = Path(__file__).resolve().parents[1] / "configs" / "fit"


def filament():
    scene = rodopt.load_scene(HERE / "filament.yaml")
    for i in range(3):
        scene = scene.replace(f"rod.stiffness[{i}]", [5e-3, 5e-3, 4e-3][i])
    eq = rodopt.solve(scene.with_elements(400)).equilibrium
    rng = np.random.default_rng(14)
    s = np.linspace(0.008, 0.2, 25)
    pts = np.stack([np.interp(s, eq.s, eq.r[:, j]) for j in range(3)], 1) + 5e-4 * rng.normal(size=(25, 3))
    pts[:, 1] = 0.0  # a photograph of the bending plane
    np.savetxt(HERE / "filament-photo.csv", pts, delimiter=",", fmt="%.6f", header="x,y,z", comments="")
    tip = eq.r[-1] + 2.5e-4 * rng.normal(size=3)
    (HERE / "filament-data.yaml").write_text(
        "# The photographed centre line and a tip position measured to 0.25 mm (scripts/make_fit_data.py):\n"
        "# the tip's weight is (0.5 mm / 0.25 mm)^2 = 4 times a photographed point's.\n"
        "points: filament-photo.csv\n"
        f"end:\n  position: [{tip[0]:.6f}, 0.0, {tip[2]:.6f}]\n"
        "weights: {points: 1.0, position: 4.0}\n")
    print("filament: tip", eq.r[-1], "written")


def hook():
    s = np.linspace(0, 1, 31)
    straight, R = 0.4, 0.2
    x = np.where(s <= straight, 0.0, R * (1 - np.cos((s - straight) / R)))
    z = np.where(s <= straight, s, straight + R * np.sin((s - straight) / R))
    np.savetxt(HERE / "hook-target.csv", np.column_stack([s, x, np.zeros_like(s), z])[1:], delimiter=",", fmt="%.8f",
               header="s,x,y,z", comments="")
    print("hook: written")


if __name__ == "__main__":
    filament()
    hook()
