"""One row per point: the columns of a batch's table, and the row of a solved point.

The table is what a user plots and filters: the parameters (one column per key path, named
by the path as given), the answer (force, end position, start moment, energy), what the
checks said (stable, cross_check, the error estimate) and where and how long it ran.

Where every check ran (``rodopt.solve``), the numbers are rodopt's answer
(``Result.answer``: the Hamiltonian solution where the cross-check agrees, Richardson's
extrapolation over meshes where it did not run) and the error columns bound those numbers;
elsewhere they are the variational solution on the point's mesh, without an error bar. The
``answer`` column says which.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    import pandas as pd

    from ..answer import Answer
    from ..result import Result

AXES = "xyz"
VECTORS = (("force", "force"), ("end", "end_position"), ("start_moment", "start_moment"), ("end_moment", "end_moment"))
# result.answer.error_estimate keys -> columns (rodopt's verdict on the answer's accuracy)
ERRORS = ("force", "start_moment", "end_position", "energy")

# point statuses besides Result.status ("converged", "failed", ...):
INVALID = "invalid"  # the scene's schema refuses the point's values (message: which key, why)
ERROR = "error"  # an unexpected exception or a lost worker (message says which); retried on resume


def output_columns() -> list[str]:
    """The answer's columns: energy, total_energy and each vector's x, y, z components."""
    vec = [f"{name}_{a}" for name, _ in VECTORS for a in AXES]
    return ["energy", "total_energy"] + vec


def columns(paths: Sequence[str]) -> list[str]:
    """Every column of results.csv, in order: index, the paths, status, the answers, stability, cross-
    check, error estimates, and how each point was solved."""
    return (["index", *paths, "status", *output_columns(), "stable", "negative_eigenvalues", "cross_check",
             *[f"error_{k}" for k in ERRORS], "answer", "elements", "checks", "start", "iterations", "solver_status",
             "seconds", "worker", "message", "saved"])


# numeric columns (float64 in the table, NaN where nothing applies); the rest are text or nullable
FLOATS = ("energy", "total_energy", *[f"{n}_{a}" for n, _ in VECTORS for a in AXES],
          *[f"error_{k}" for k in ERRORS], "seconds")
INTEGERS = ("index", "negative_eigenvalues", "elements", "iterations")
TEXT = ("status", "cross_check", "answer", "checks", "start", "solver_status", "worker", "message", "saved")


def error_estimate(answer: Answer | None) -> dict[str, float]:
    """The answer's error_estimate as {key: float} (NaN where rodopt gives none)."""
    est = getattr(answer, "error_estimate", None)
    out = {}
    for k in ERRORS:
        v = est.get(k) if isinstance(est, dict) else None
        out[k] = _float(v)
    return out


def _float(v) -> float:
    if v is None or isinstance(v, (bool, str)):
        return math.nan
    try:
        arr = np.asarray(v, float)
    except (TypeError, ValueError):
        return math.nan
    return float(np.linalg.norm(arr)) if arr.ndim else float(arr)


def empty_row(index: int, point: dict[str, float]) -> dict:
    """A row with the point's values and nothing solved (NaN numbers, empty texts)."""
    row = {"index": index, **point}
    row.update({c: math.nan for c in FLOATS})
    row.update(status="", stable=None, negative_eigenvalues=None, cross_check="not run", answer="", elements=None,
               checks="", start="", iterations=None, solver_status="", worker="", message="", saved="")
    return row


def row_of(index: int, point: dict[str, float], result: Result, *, checks: str, start: str) -> dict:
    """The row of a solved point (converged or not: a failed point's numbers are its last
    iterate's, for diagnosis; its status says it failed): rodopt's answer where one was
    formed, else the variational solution."""
    row = empty_row(index, point)
    v = result.variational
    e = v.equilibrium
    answer = result.answer
    row["status"] = str(result.status)
    # the load potential is the variational solution's alone (an answer gives the elastic energy)
    row["total_energy"] = float(e.extras.get("total_energy", math.nan))
    if answer is not None:
        vectors = {k: answer.values[k] for k in ("force", "end_position", "start_moment", "end_moment")}
        row["energy"] = float(answer.values["energy"])
        row["answer"] = str(answer.source)
    else:
        vectors = {k: getattr(e, k) for k in ("force", "end_position", "start_moment", "end_moment")}
        row["energy"] = float(e.energy)
        row["answer"] = "variational" if result.converged else ""
    for name, attr in VECTORS:
        vec = np.asarray(vectors[attr], float)
        for j, a in enumerate(AXES):
            row[f"{name}_{a}"] = float(vec[j])
    st = v.stability
    if st is not None:
        row["stable"] = bool(st.stable)
        row["negative_eigenvalues"] = int(st.negative_eigenvalues)
    row["cross_check"] = str(result.sections.get("cross_check", "not run"))
    for k, val in error_estimate(answer).items():
        row[f"error_{k}"] = val
    row.update(checks=checks, start=start, elements=int(v.elements), iterations=int(v.iterations),
               solver_status=str(getattr(v, "solver_status", None) or v.status),
               message=str(result.why))
    return row


def frame(rows: list[dict], paths: Sequence[str]) -> pd.DataFrame:
    """The rows as a DataFrame with the batch's columns and dtypes, sorted by index."""
    import pandas as pd

    cols = columns(paths)
    df = pd.DataFrame.from_records(rows, columns=cols) if rows else pd.DataFrame({c: [] for c in cols})
    for c in cols:
        if c in FLOATS or c in paths:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype("float64")
        elif c in INTEGERS:
            df[c] = pd.array(df[c].tolist(), dtype="Int64")
        elif c == "stable":
            df[c] = pd.array([None if (x is None or (isinstance(x, float) and math.isnan(x))) else bool(x)
                              for x in df[c].tolist()], dtype="boolean")
        else:
            df[c] = df[c].fillna("").astype(str)
    if len(df):
        df = df.sort_values("index", kind="stable").reset_index(drop=True)
    return df
