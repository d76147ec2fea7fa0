"""Continuation: follow an equilibrium while one scalar of the scene changes (rodopt sweep).

    from rodopt.continuation import sweep
    result = sweep(scene, param="ends.end.rotation.angle", to=9.0, steps=20)
    result.rows, result.bifurcations, result.status, result.message

``parameter`` (a scene scalar as p(value)), ``arclength`` (pseudo-arclength predictor and
corrector), ``locate`` (where along a step the Morse index changes: a secant on the crossing
eigenvalue bracketed by the count), ``sweep`` (the driver: steps, labels, locating Morse-index
changes, branch switching), ``summary`` (counts and plain words), ``shooting`` (a sweep by Hamiltonian
shooting). The first-order conditions and Newton on them are the model layer's
(rodopt.variational.kkt); the sweep directory is written by rodopt.io.sweep, its diagram
drawn by rodopt.report.sweep_diagram.
"""

from .sweep import SweepResult, SweepSettings, sweep

__all__ = ["SweepResult", "SweepSettings", "sweep"]
