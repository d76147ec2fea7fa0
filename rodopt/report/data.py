"""A saved run directory, read back: result.json, the arrays, the scene, the checks along s."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..equilibrium import Equilibrium
from ..io.hamiltonian import HAMILTONIAN, HAMILTONIAN_LAST
from ..io.rundir import LAST_ITERATE, SOLUTION, OutputError, read_result

if TYPE_CHECKING:
    import os


def equilibrium_from(arrays: dict, method: str, energy: float = float("nan")) -> Equilibrium:
    """An Equilibrium from saved node arrays (as in solution.npz; other arrays become extras)."""
    return Equilibrium.from_arrays(arrays, method, energy)


def _load(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError) as e:
        raise OutputError(f"{path}: cannot read ({e})") from None


@dataclass
class Run:
    """A saved run as the report reads it: result.json, the variational and Hamiltonian
    equilibria from their .npz files, the pictures result.json lists, and notes on what was
    missing."""
    directory: Path
    result: dict
    variational: Equilibrium | None
    hamiltonian: Equilibrium | None
    variational_converged: bool
    hamiltonian_converged: bool
    notes: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        """The scene's name, else the directory's."""
        return str(self.result.get("scene", self.directory.name))

    @cached_property
    def scene(self):
        """The scene re-validated from result.json (None if it no longer validates)."""
        from ..scene import build_scene
        from ..scene.errors import SceneError

        raw = self.result.get("scene_input")
        if not isinstance(raw, dict):
            return None
        try:
            return build_scene(raw)
        except SceneError as e:
            self.notes.append(f"the saved scene no longer validates: {e}")
            return None

    @property
    def pictures(self) -> list[str]:
        """File names listed under result.json's "pictures" (relative to the directory)."""
        pics = self.result.get("pictures") or []
        return [str(p) for p in pics] if isinstance(pics, (list, tuple)) else []

    @property
    def elements(self) -> int | None:
        """The variational solution's number of elements N."""
        return self.result.get("variational", {}).get("elements")


def read_run(directory: str | os.PathLike) -> Run:
    """A run directory as a Run (raises OutputError where result.json is unreadable)."""
    d = Path(directory)
    if not d.is_dir():
        raise OutputError(f"{d}: not a run directory")
    result = read_result(d)
    v = result.get("variational", {})
    h = result.get("hamiltonian", {}) if isinstance(result.get("hamiltonian"), dict) else {}
    arrays, v_ok = _load(d / SOLUTION), True
    if arrays is None:
        arrays, v_ok = _load(d / LAST_ITERATE), False
    ham, h_ok = _load(d / HAMILTONIAN), True
    if ham is None:
        ham, h_ok = _load(d / HAMILTONIAN_LAST), False
    return Run(
        directory=d,
        result=result,
        variational=equilibrium_from(arrays, "variational", v.get("energy") or np.nan) if arrays is not None else None,
        hamiltonian=equilibrium_from(ham, "hamiltonian", h.get("energy") or np.nan) if ham is not None else None,
        # an unconfirmed answer is a converged solve (exit 5), not a last iterate
        variational_converged=v_ok and result.get("status") in ("converged", "unconfirmed"),
        hamiltonian_converged=h_ok and h.get("converged") is True,
    )


def along_s(run: Run) -> dict:
    """Residuals, drifts and differences along s for the plots (empty where not available)."""
    from ..checks import balance, comparison, integrals

    out: dict = {}
    scene = run.scene
    if scene is None:
        return out
    from ..scene.loads import load_model

    rod = scene.rod
    loads = load_model(scene)
    for label, eq in (("variational", run.variational), ("hamiltonian", run.hamiltonian)):
        if eq is None:
            continue
        try:
            b = balance.balance(eq, rod, loads)
        except (KeyError, ValueError):
            continue
        out[f"balance_{label}"] = (b["s"], np.linalg.norm(b["body"], axis=-1),
                                   b.get("s_fixed", b["s"]), np.linalg.norm(b["fixed"], axis=-1))
        out[f"drift_{label}"] = {k: integrals.drift_along(v) for k, v in integrals.along(eq, rod, loads).items()}
    if run.variational is not None and run.hamiltonian is not None:
        out["differences"] = comparison.differences(run.variational, run.hamiltonian)
    return out
