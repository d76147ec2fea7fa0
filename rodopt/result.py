"""What one run produced: the variational solution and whatever checks ran on it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .scene.schema import Scene
from .variational.solve import VariationalResult

if TYPE_CHECKING:
    from collections.abc import Sequence

    from .equilibrium import Equilibrium
    from .sensitivity import Sensitivities


def jsonable(value: Any) -> Any:
    """Plain JSON values: arrays to lists, NaN and infinities to null."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


CONVERGED, UNCONFIRMED, FAILED = "converged", "unconfirmed", "failed"


@dataclass
class Result:
    """What one run produced: the scene, the variational solve
    (rodopt.variational.solve.VariationalResult) and the further sections keyed by their result.json
    name (hamiltonian, comparison, stability, sensitivities, ...). ``repr`` shows a few lines;
    ``to_dict()`` is result.json."""
    scene: Scene
    variational: VariationalResult
    # Further sections (hamiltonian, comparison, stability, ...) keyed by their result.json name.
    sections: dict[str, Any] = field(default_factory=dict)
    # The answer rodopt stands behind (rodopt.answer.Answer), None where the solve failed.
    answer: Any = None

    @property
    def converged(self) -> bool:
        """The variational solve converged (whether or not its answer is confirmed)."""
        return self.variational.converged

    @property
    def status(self) -> str:
        """``converged``: an answer backed by an independent check (the Hamiltonian
        cross-check agreeing, or, where the shooting failed or did not run, three meshes
        converging at the declared order), meeting discretisation.accuracy where one is asked;
        ``unconfirmed``: a converged solve whose answer is not backed (the cross-check says
        disagree or under-resolved, the meshes do not converge at order 2, the accuracy is
        not met), exit status 5; ``failed``: the variational solve did not converge."""
        if not self.converged:
            return FAILED
        a = self.answer
        if a is None:
            return CONVERGED  # no answer was formed (an equilibrium built by hand)
        if not a.confirmed or a.meets_accuracy is False:
            return UNCONFIRMED
        return CONVERGED

    @property
    def why(self) -> str:
        """One line: why the status is what it is, and what to do where it is not converged."""
        if not self.converged:
            return self.variational.message
        if self.answer is None:
            return "converged"
        return self.answer.reason

    @property
    def equilibrium(self) -> Equilibrium:
        """The variational equilibrium (rodopt.equilibrium.Equilibrium): r(s), q(s), m(s), n, the
        energy (7.137); the last iterate where the solve did not converge."""
        return self.variational.equilibrium

    @property
    def summary(self) -> dict | None:
        """The engineering summary (rodopt.summary) of a converged result; None otherwise
        (a last iterate is not an equilibrium to summarise)."""
        if not self.converged:
            return None
        if "_summary" not in self.__dict__:
            from .summary import engineering_summary

            self.__dict__["_summary"] = engineering_summary(self.scene, self.equilibrium)
        return self.__dict__["_summary"]

    def sensitivities(self, paths: str | Sequence[str], *, hamiltonian: bool = True) -> Sensitivities:
        """Derivatives of the answers (force, moments, end position and frame, energy, r(s),
        q(s)) with respect to scalars of the scene by key path, e.g. ``["ends.end.force[0]",
        "rod.stiffness[1]"]``: see rodopt.sensitivity. Kept with the result, so that
        ``to_dict()`` (result.json) has them under ``sensitivities``."""
        from .sensitivity import sensitivities

        out = sensitivities(self, paths, hamiltonian=hamiltonian)
        earlier = self.sections.get("sensitivities")
        self.sections["sensitivities"] = earlier.merged(out) if earlier is not None else out
        return out

    def to_dict(self) -> dict:
        """result.json as a plain mapping: status, scene, version, the engineering summary, the rod and
        its constitutive law, the variational solve and every further section (NaN as null)."""
        from . import __version__
        from .constitutive import constitutive_of
        from .summary.rod import rod_properties

        out = {
            "status": self.status,
            "scene": self.scene.name,
            "rodopt_version": __version__,
            **({"summary": self.summary} if self.summary is not None else {}),
            "message": self.why,
            **({"answer": self.answer.to_dict()} if self.answer is not None else {}),
            "rod": rod_properties(self.scene.rod),
            "constitutive": constitutive_of(self.scene.rod).describe(),
            "variational": self.variational.to_dict(),
        }
        for key, section in self.sections.items():
            out[key] = section.to_dict() if hasattr(section, "to_dict") else section
        out["scene_input"] = self.scene.raw
        return jsonable(out)

    def __repr__(self) -> str:
        from .reprs import result

        return result(self)

    def _repr_pretty_(self, printer, cycle) -> None:  # IPython: the same few lines
        printer.text(repr(self))
