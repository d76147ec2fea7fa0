"""along.csv: the solution node by node, one row a node, for spreadsheets and pandas
(``pandas.read_csv(path, comment="#")``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..equilibrium import Equilibrium
    from ..result import Result
    from ..scene.schema import Scene

ALONG = "along.csv"
LAST_ITERATE_ALONG = "last_iterate_along.csv"

COLUMNS = ("s", "x", "y", "z",
           "d1x", "d1y", "d1z", "d2x", "d2y", "d2z", "d3x", "d3y", "d3z",
           "u1", "u2", "u3", "m1", "m2", "m3", "mx", "my", "mz", "nx", "ny", "nz")  # fmt: skip
STRESS_COLUMNS = ("bending_stress", "axial_stress", "normal_stress", "shear_stress")


def along_table(scene: Scene, eq: Equilibrium) -> tuple[list[str], np.ndarray]:
    """Column names and values (one row per node) of an equilibrium; with a section, the
    stresses of rodopt.summary.stresses as well."""
    from ..summary.errors import DoesNotApply
    from ..summary.stresses import along as stresses_along

    D = eq.directors  # (N+1, 3, 3), columns d1, d2, d3
    cols = [eq.s[:, None], eq.r, D[:, :, 0], D[:, :, 1], D[:, :, 2], eq.u, eq.m, eq.moment_fixed, eq.n_along]
    names = list(COLUMNS)
    try:
        st = stresses_along(scene, eq)
    except DoesNotApply:
        st = None
    if st is not None:
        cols += [st[k][:, None] for k in ("bending", "axial", "normal", "shear")]
        names += list(STRESS_COLUMNS)
    return names, np.hstack(cols)


def write_along(stage: Path, result: Result) -> str:
    """along.csv (last_iterate_along.csv for a run that did not converge); returns the name."""
    eq = result.equilibrium
    converged = result.converged
    name = ALONG if converged else LAST_ITERATE_ALONG
    names, table = along_table(result.scene, eq)
    head = [f"rodopt along.csv: scene {result.scene.name!r}, {eq.method} solution, {len(eq.s) - 1} elements, "
            "one row per node" + ("" if converged else "; NOT CONVERGED: the last iterate, not a solution"),
            "units: the scene's own (s, x, y, z as rod.length; u in 1/length; m in stiffness/length; "
            "n in stiffness/length^2; stresses in force/length^2)",
            "d1, d2, d3: the directors (fixed frame); u1..u3 strains and m1..m3 moments in body components "
            "(m_i = m.d_i); mx..mz the moment in the fixed frame; n the force of the s+ side on the s- side"]
    with open(stage / name, "w") as f:
        for line in head:
            f.write(f"# {line}\n")
        f.write(",".join(names) + "\n")
        np.savetxt(f, table + 0.0, delimiter=",", fmt="%.17g")  # + 0.0: no "-0"
    return name
