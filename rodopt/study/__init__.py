"""Convergence studies: every route's time and error on a ladder of meshes (issue 5)."""

from .extrapolate import RICHARDSON, ROMBERG, extrapolate, fitted_order, pareto_front
from .run import DEFAULT_LADDER, Point, Study, StudyError, recommend, run_study

__all__ = ["DEFAULT_LADDER", "Point", "RICHARDSON", "ROMBERG", "Study", "StudyError", "extrapolate", "fitted_order",
           "pareto_front", "recommend", "run_study"]
