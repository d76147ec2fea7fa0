"""result.json's ``rod``: the stiffness used and, with a section, its properties."""

from __future__ import annotations

from ..scene.schema import Rod


def rod_properties(rod: Rod) -> dict:
    """``stiffness`` (the K of the solve: [K1, K2, K3], a 3x3 matrix, or {s, values}), where it came from,
    and with a section its properties (at the table's s when tapered) and the material."""
    K = rod.stiffness
    out: dict = {"length": rod.length,
                 "stiffness": list(K.constant) if K.constant is not None else {"s": list(K.s), "values": [list(v) for v in K.values]},
                 "stiffness_from": "rod.stiffness" if rod.section is None else "rod.section and rod.material (E I1, E I2, G J)"}
    if K.matrix:  # a coupled stiffness: the matrices themselves
        mats = [M.tolist() for M in K.matrices()]
        out["stiffness"] = mats[0] if K.constant is not None else {"s": list(K.s), "values": mats}
    if rod.section is not None:
        sec = rod.section.at_stations()
        props = sec.to_dict()
        if rod.section.s is not None:
            props = {"s": list(rod.section.s), **props}
        else:  # one station: plain numbers
            props = {k: (v[0] if isinstance(v, list) else v) for k, v in props.items()}
        out["section"] = props
        out["material"] = rod.material.material().to_dict()
        if K.constant is None:
            out["stiffness_table_error"] = rod.stiffness_table_error
    return out
