"""Sensitivities: derivatives of every answer with respect to any scalar of the scene.

    result = rodopt.solve(scene)
    sens = result.sensitivities(["ends.end.force[0]", "rod.stiffness[1]"])
    sens["ends.end.force[0]"]["end_position"]        # d r(L) / d F_x, in the scene's units

The derivatives of ``force``, ``start_moment``, ``end_moment``, ``end_position``,
``end_quaternion``, ``energy`` and of ``r(s)``, ``q(s)`` at the nodes come from the implicit
function theorem on the KKT system of the converged solve (rodopt.sensitivity.variational),
the chain rule from the scene's number to the NLP's parameters and from the NLP's solution
to the answers through rodopt's own set-up and post-processing (rodopt.sensitivity.stencil).
Where the shooting cross-check converged, the same derivatives come again from the
shooting's Newton matrix (rodopt.sensitivity.shooting), and the two are compared. At a fold
or a bifurcation (a singular reduced Hessian) the status says so and no number is given.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..scene.errors import SceneError
from ..scene.supports import supports_of
from .outputs import ALONG, END, OUTPUTS, output_units, outputs_of
from .scalars import base_scene, expand, scalar, split_paths
from .symmetry import gauge_part, generators
from .variational import Linearisation, Unavailable

if TYPE_CHECKING:
    from collections.abc import Sequence

    from ..result import Result
    from ..scene.schema import Scene

METHOD = ("implicit function theorem on the KKT system of the converged solve (one factorisation, one "
          "back-substitution per scalar; dF/dp by CasADi forward AD); chain rule from the scene's number to the "
          "NLP's parameters and from the solution to the answers by a fourth-order difference stencil through "
          "rodopt's own set-up and post-processing (exact for affine dependences)")
COMPUTED, SINGULAR, UNAVAILABLE = "computed", "singular", "unavailable"


def check_paths(scene: Scene, paths: str | Sequence[str], *, key: str = "sensitivities") -> list[str]:
    """The scalar paths asked for, validated before any solve (SceneError naming the first bad one)."""
    if isinstance(paths, str):
        paths = split_paths(paths)
    paths = list(paths)
    if not paths:
        raise SceneError(key, "no key path given (e.g. ends.end.force[0])")
    base = base_scene(scene)
    seen = []
    for p in paths:
        scalar(base, p, key=key)
        if p in seen:
            raise SceneError(key, f"{p!r} is named twice")
        seen.append(p)
    return seen


@dataclass
class PathSensitivity:
    """The derivatives of the answers with respect to one scalar of the scene."""

    path: str
    value: float
    status: str  # computed, singular or unavailable
    message: str = ""
    derivatives: dict[str, np.ndarray] | None = None
    hamiltonian: dict[str, np.ndarray] | None = None
    hamiltonian_status: str = "not run"
    hamiltonian_message: str = ""
    comparison: dict | None = None
    notes: list[str] = field(default_factory=list)
    stencil: str = ""

    def __getitem__(self, output: str) -> np.ndarray:
        if output not in OUTPUTS:
            raise KeyError(f"{output!r}: expected one of {', '.join(OUTPUTS)}")
        if self.derivatives is None:
            raise ValueError(f"no derivatives with respect to {self.path}: {self.message}")
        return self.derivatives[output]

    def to_dict(self) -> dict:
        """result.json's sensitivities.<path>: the status, the derivatives of every output with
        their units and stencil, the Hamiltonian route's and their comparison, and notes."""
        out: dict = {"status": self.status, "message": self.message, "value": self.value}
        if self.derivatives is not None:
            out.update({k: self.derivatives[k] for k in OUTPUTS})
            out["units"] = f"d(output)/d({self.path}) in the scene's units: the output's unit per unit of {self.path}"
            out["stencil"] = self.stencil
        ham: dict = {"status": self.hamiltonian_status, "message": self.hamiltonian_message}
        if self.hamiltonian is not None:
            ham.update({k: self.hamiltonian[k] for k in END})  # r(s), q(s): compared below, not repeated
        out["hamiltonian"] = ham
        if self.comparison is not None:
            out["comparison"] = self.comparison
        out["notes"] = self.notes
        return out


@dataclass
class Sensitivities:
    """Derivatives with respect to several scalars; ``sens[path][output]``."""

    entries: dict[str, PathSensitivity]
    singular: bool
    message: str
    lowest_eigenvalue: float | None
    seconds: float
    method: str = METHOD

    def __getitem__(self, path: str) -> PathSensitivity:
        return self.entries[path]

    def __iter__(self):
        return iter(self.entries)

    def __len__(self) -> int:
        return len(self.entries)

    def __contains__(self, path) -> bool:
        return path in self.entries

    def merged(self, other: "Sensitivities") -> "Sensitivities":
        """These sensitivities and ``other``'s together (other's entries win on a shared path)."""
        return Sensitivities({**self.entries, **other.entries}, other.singular, other.message, other.lowest_eigenvalue,
                             self.seconds + other.seconds, other.method)

    def to_dict(self) -> dict:
        """result.json's ``sensitivities``: one entry per key path (every path has a dot, so
        none collides with a scene's key)."""
        out = {p: e.to_dict() for p, e in self.entries.items()}
        for e in out.values():
            e["method"] = self.method
            e["lowest_eigenvalue"] = self.lowest_eigenvalue
        return out


def compare(variational: dict, hamiltonian: dict, units: dict, scale: float, factor: float,
            generators: list | tuple = ()) -> dict:
    """The two routes' derivatives side by side: per output the largest difference, and that
    relative to max(|Hamiltonian derivative|, the output's natural size per unit of the
    scalar's size), as the cross-check measures the force against max(|n|, K0/L^2): a
    derivative that vanishes (m(L) at a free end) is compared with its natural scale.
    ``generators`` (rodopt.sensitivity.symmetry): where the scene has a family of equilibria,
    the multiple of each symmetry's generator that the two gauges make the derivatives differ
    by is taken out first (``gauge``), so that only what no gauge explains is compared."""
    sizes, raw = {}, {}
    for k in OUTPUTS:
        a, b = np.asarray(variational[k], float), np.asarray(hamiltonian[k], float)
        sizes[k] = max(float(np.max(np.abs(b))) if b.size else 0.0, units[k] / scale)
        raw[k] = a - b
    c, rest = gauge_part(raw, list(generators), sizes)
    diff = {k: float(np.max(np.abs(rest[k]))) if rest[k].size else 0.0 for k in OUTPUTS}
    relative = {k: diff[k] / sizes[k] for k in OUTPUTS}
    worst = max(relative.values())
    out = {"difference": diff, "relative_difference": relative, "max_relative_difference": worst,
           "verdict": "agree" if worst <= factor else "disagree", "threshold": factor,
           "note": "differences of the O(h^2)-accurate variational derivatives from the shooting's; the threshold "
                   "is the cross-check's, agreement_factor (lambda h)^2, relative"}
    if len(c):
        out["gauge"] = {"coefficients": c.tolist(),
                        "largest_difference_explained": float(max(np.max(np.abs(raw[k] - rest[k])) / sizes[k]
                                                                  for k in OUTPUTS)),
                        "note": "the scene has a family of equilibria (a symmetry, see variational.gauges) and the "
                                "routes hold different members: their derivatives differ by these multiples of the "
                                "symmetry's generator, taken out before comparing (invariants are unaffected)"}
    return out


def _threshold(result) -> float:
    """The relative discretisation error the cross-check allows, agreement_factor (lambda h)^2."""
    from ..checks.comparison import wavenumber

    scene = result.scene
    eq = result.variational.equilibrium
    h = float(np.max(np.diff(eq.s)))
    return float(scene.hamiltonian.agreement_factor * (wavenumber(scene, eq) * h) ** 2)


def sensitivities(result: Result, paths: str | Sequence[str], *, hamiltonian: bool = True, key: str = "sensitivities") -> Sensitivities:
    """Derivatives of the answers of a converged ``rodopt.Result`` with respect to the scalars
    at ``paths`` (key paths; a comma-separated string is split). SceneError for a path that
    is not a number of the scene; numerical trouble (a fold, a failed shooting) is a status."""
    t0 = time.perf_counter()
    paths = check_paths(result.scene, paths, key=key)
    try:
        lin = Linearisation(result.scene, result.variational, stability=result.variational.stability)
    except Unavailable as e:
        entries = {p: PathSensitivity(p, scalar(base_scene(result.scene), p, key=key).value, UNAVAILABLE, str(e))
                   for p in paths}
        return Sensitivities(entries, False, str(e), None, time.perf_counter() - t0)
    shooting, why = None, "the Hamiltonian route was not asked for"
    ham_result = result.sections.get("hamiltonian") if hamiltonian else None
    if hamiltonian and not lin.singular:
        from .shooting import ShootingLinearisation

        try:
            shooting = ShootingLinearisation(lin.scene, ham_result)
        except Unavailable as e:
            why = str(e)
        except RuntimeError as e:  # CasADi could not integrate the flow
            why = f"the shooting failed: {str(e).splitlines()[0]}"
    units = output_units(lin.scene)
    gens = generators(supports_of(lin.scene), result.variational.equilibrium)
    factor = _threshold(result)
    entries = {}
    for p in paths:
        value = scalar(lin.scene, p, key=key).value
        if lin.singular:
            entries[p] = PathSensitivity(p, value, SINGULAR, lin.message)
            continue
        try:
            d = lin.direction(p, key=key)
        except Unavailable as e:
            entries[p] = PathSensitivity(p, value, UNAVAILABLE, str(e))
            continue
        derivs = lin.derivative(d, lambda r: outputs_of(r.equilibrium))
        entry = PathSensitivity(p, value, COMPUTED, "computed", derivatives=derivs, stencil=d.stencil.kind)
        if d.broken:
            entry.notes.append(f"changing {p} breaks a symmetry of the scene ({', '.join(d.broken)}): the derivative is "
                               "that of the equilibrium the solve's gauge holds, one member of a family that the change "
                               "selects from; invariants are unaffected")
        if shooting is not None:
            try:
                entry.hamiltonian = shooting.derivatives(d)
                entry.hamiltonian_status, entry.hamiltonian_message = COMPUTED, "computed"
                entry.comparison = compare(derivs, entry.hamiltonian, units, d.scalar.scale, factor, gens)
            except Unavailable as e:
                entry.hamiltonian_status, entry.hamiltonian_message = UNAVAILABLE, str(e)
            except RuntimeError as e:
                entry.hamiltonian_status, entry.hamiltonian_message = UNAVAILABLE, str(e).splitlines()[0]
        else:
            entry.hamiltonian_status = "not run" if not hamiltonian else UNAVAILABLE  # singular paths were settled above
            entry.hamiltonian_message = why
        entries[p] = entry
    return Sensitivities(entries, lin.singular, lin.message, lin.lowest_eigenvalue, time.perf_counter() - t0)


__all__ = ["ALONG", "END", "METHOD", "OUTPUTS", "PathSensitivity", "Sensitivities", "check_paths", "expand",
           "sensitivities"]
