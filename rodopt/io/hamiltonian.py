"""hamiltonian.npz: the shooting solution's arrays (hamiltonian_last_iterate.npz when it failed)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .rundir import write_arrays

if TYPE_CHECKING:
    from ..result import Result

HAMILTONIAN = "hamiltonian.npz"
HAMILTONIAN_LAST = "hamiltonian_last_iterate.npz"


def write_hamiltonian(stage: Path, result: Result) -> list[str]:
    """hamiltonian.npz (hamiltonian_last_iterate.npz when the shooting failed) in the staging
    directory, where the result has a Hamiltonian solution; returns the names written."""
    h = result.sections.get("hamiltonian")
    eq = getattr(h, "equilibrium", None)
    if eq is None:
        return []
    name = HAMILTONIAN if h.converged else HAMILTONIAN_LAST
    write_arrays(Path(stage) / name, eq.arrays())
    return [name]
