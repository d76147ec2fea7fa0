"""A scene's own Ipopt options (``solver.ipopt``), checked where solvers are made.

Ipopt refuses an unknown option or a wrong type only when a solver is built. Scene
validation never builds one (it runs for every scene of a batch or a sweep), so the model
layer probes each option on a one-variable problem before its first solve with it, and a bad
one is refused there as a SceneError naming its key, before any solve (``rodopt check``
probes too).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

from ..scene.errors import SceneError


def check_ipopt_options(ipopt: dict) -> None:
    """Raise SceneError("solver.ipopt.<key>") for the first option Ipopt refuses."""
    for key, value in ipopt.items():
        why = _refusal(key, value)
        if why is not None:
            raise SceneError(f"solver.ipopt.{key}", why)


@lru_cache(maxsize=256)
def _refusal(key: str, value) -> str | None:
    x = ca.MX.sym("x")
    try:
        ca.nlpsol("probe", "ipopt", {"x": x, "f": x**2}, {"ipopt": {key: value, "print_level": 0, "sb": "yes"},
                                                         "print_time": False})
    except RuntimeError as e:
        text = str(e)
        if "No such IPOPT option" in text:
            return "not an Ipopt option"
        if "type mismatch" in text or "is_" in text:
            return f"Ipopt does not accept the value {value!r} (wrong type)"
        return f"Ipopt refused it: {text.strip().splitlines()[-1]}"
    return None
