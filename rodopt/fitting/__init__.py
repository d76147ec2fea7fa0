"""Fitting a scene's numbers to measured shapes and end quantities (inverse problems).

    fitted = rodopt.fit(scene, "shape.csv", free=["rod.stiffness[1]"])
    fitted.parameters, fitted.standard_errors, fitted.correlation, fitted.status

Levenberg-Marquardt on the exact sensitivities (rodopt.sensitivity), every iterate an
equilibrium; standard errors from the Jacobian at the optimum and the residual variance;
an unidentifiable combination reported as such. Inverse design is the same: free a table
(its values at the breakpoints) and fit to a target shape, with ``smooth`` for regularity.
"""

from .data import DataError, FitData, load_data
from .leastsq import CONVERGED, NOT_CONVERGED, UNIDENTIFIABLE, FitResult, fit

__all__ = ["CONVERGED", "DataError", "FitData", "FitResult", "NOT_CONVERGED", "UNIDENTIFIABLE", "fit", "load_data"]
