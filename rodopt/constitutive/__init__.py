"""The constitutive law of a rod (7.148-7.156), read by the whole pipeline.

``constitutive_of(rod)`` gives the law and the rod's numbers: the quadratic energy with a
diagonal stiffness (``Diagonal``, every formula explicit as it always was), a quadratic form
with a full symmetric positive-definite stiffness matrix (``Coupled``, bend-twist coupling),
or a user expression (``Expression``, any strictly convex W(w, s), phi by Newton). Each law
gives W, dW/dw, d2W/dw2, phi = (dW/dw)^-1 and W* in CasADi SX and in numpy; nothing else in
rodopt writes a constitutive formula.
"""

from __future__ import annotations

from pathlib import Path

from ..scene.schema import Rod
from .expression import Expression
from .law import Law
from .matrix import Coupled
from .quadratic import Diagonal
from .rod import Constitutive


def sources() -> list[Path]:
    """The files whose code defines a law's functions: generated-code caches hash them."""
    here = Path(__file__).parent
    return sorted(here.glob("*.py")) + [here.parent / "scene" / "energy.py"]


def law_of(rod: Rod) -> Law:
    """The rod's constitutive form: its energy expression (rod.energy), else a coupled quadratic
    where the stiffness is a matrix, else the diagonal quadratic (7.152)."""
    if rod.energy is not None:
        return Expression(rod.energy.expression, tuple(rod.energy.parameters))
    # a stiffness given as a matrix keeps its form when its coupling is zero, so that a sweep
    # of an off-diagonal entry from 0 keeps one problem layout
    return Coupled() if rod.stiffness.coupled or rod.stiffness.matrix else Diagonal()


def constitutive_of(rod: Rod) -> Constitutive:
    """The rod's law with its numbers, in physical units (``.scaled()`` for dimensionless ones)."""
    return Constitutive(law_of(rod), rod)


__all__ = ["Constitutive", "Coupled", "Diagonal", "Expression", "Law", "constitutive_of", "law_of", "sources"]
