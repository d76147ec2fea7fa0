"""rod.section + rod.material in scenes: validation, the stiffness they give, which way it
bends, tapers, and what result.json says about them."""

import json

import numpy as np

import pytest
from scipy.integrate import quad
from test_cli import cli

import rodopt
from rodopt import sections
from rodopt.variational.solve import solve_variational

STEEL = {"youngs_modulus": 2.0e11, "shear_modulus": 8.0e10}
STRIP = {"shape": "rectangle", "width": 0.02, "thickness": 0.0005}


def scene(section=STRIP, material=STEEL, force=(0, 1e-4, 0), L=0.3, elements=60, **rod):
    body = {"length": L, **({"section": section} if section is not None else {}),
            **({"material": material} if material is not None else {}), **rod}
    return {"name": "strip", "rod": body,
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": list(force)}},
            "discretisation": {"elements": elements}, "hamiltonian": {"enabled": False}, "solver": {"stability": False}}


BAD = [
    (dict(section=None, material=None), "rod.stiffness: required: give stiffness: [K1, K2, K3], or section: and material:"),
    (dict(stiffness=[1, 1, 1]), "rod.section: give either stiffness or section + material, not both"),
    (dict(material=None), "rod.material: required with section: {youngs_modulus, shear_modulus or poissons_ratio}"),
    (dict(section=None), "rod.section: required with material: {shape, and its dimensions}"),
    (dict(section={"shape": "rectangle", "width": 0.02}), "rod.section.thickness: required for shape rectangle (it takes width, thickness)"),
    (dict(section={"shape": "circle", "diameter": 0.01, "width": 0.02}), "rod.section.width: does not apply to shape circle (it takes diameter)"),
    (dict(section={"shape": "rectangle", "width": 0.02, "thickness": 0}), "rod.section.thickness: must be positive, got 0"),
    (dict(section={"shape": "tube", "outer_diameter": 0.01, "inner_diameter": 0.01}), "rod.section.inner_diameter: must lie in [0, outer_diameter)"),
    (dict(section={"shape": "square", "width": 1}), "rod.section.shape: input should be 'rectangle', 'circle', 'tube' or 'ellipse' (got 'square')"),
    (dict(section={"shape": "rectangle", "width": [0.02, 0.01], "thickness": 0.001}), "rod.section.width: a list of values needs the arc lengths s"),
    (dict(section={"shape": "rectangle", "s": [0, 0.3], "width": [0.02], "thickness": 0.001}), "rod.section.width: expected 2 values (one per s), got 1"),
    (dict(section={"shape": "rectangle", "s": [0, 0.2], "width": [0.02, 0.01], "thickness": 0.001}), "rod.section.s: the table must run from s = 0 to s = length = 0.3, got 0 to 0.2"),
    (dict(section={"shape": "rectangle", "s": [0, 0.2, 0.1], "width": 0.02, "thickness": 0.001}), "rod.section.s: must be non-decreasing"),
    (dict(section={"shape": "circle", "diameter": "5mm"}), "rod.section.diameter: expected a number, got '5mm'"),
    (dict(material={"youngs_modulus": 2e11}), "rod.material: give shear_modulus or poissons_ratio beside youngs_modulus"),
    (dict(material={"youngs_modulus": 2e11, "shear_modulus": 8e10, "poissons_ratio": 0.3}), "rod.material.poissons_ratio: give shear_modulus or poissons_ratio, not both"),
    (dict(material={"youngs_modulus": 2e11, "poissons_ratio": 0.5000001}), "rod.material.poissons_ratio: must lie in (-1, 0.5]"),
    (dict(material={"youngs_modulus": 0, "poissons_ratio": 0.3}), "rod.material.youngs_modulus: input should be greater than 0, got 0"),
    (dict(material={"youngs_modulus": 2e11, "shear_modulus": 8e10, "density": 7850}), "rod.material.density: unknown key"),
]


@pytest.mark.parametrize("change,message", BAD)
def test_bad_sections_and_materials_name_the_key(change, message):
    with pytest.raises(rodopt.SceneError) as e:
        rodopt.load_scene(scene(**change))
    assert str(e.value).startswith(message), str(e.value)
    assert "\n" not in str(e.value)


def test_bad_section_exits_2_with_one_line(tmp_path):
    (tmp_path / "s.yaml").write_text("rod:\n  length: 0.3\n  section: {shape: rectangle, width: 0.02}\n"
                                     "  material: {youngs_modulus: 2.0e11, shear_modulus: 8.0e10}\n"
                                     "ends:\n  start: {position: [0, 0, 0], rotation: identity}\n")
    p = cli("check", "s.yaml", cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [p.stderr.strip()] and "rod.section.thickness" in p.stderr
    assert "Traceback" not in p.stderr
    assert not any(tmp_path.glob("runs"))


def test_section_gives_the_stiffness_and_check_says_so(tmp_path):
    s = rodopt.load_scene(scene())
    strip = sections.rectangle(0.02, 0.0005)
    assert s.rod.stiffness.constant == pytest.approx([2e11 * strip.I1, 2e11 * strip.I2, 8e10 * strip.J], rel=1e-15)
    nu = rodopt.load_scene(scene(material={"youngs_modulus": 2e11, "poissons_ratio": 0.25}))
    assert nu.rod.stiffness.constant == pytest.approx(s.rod.stiffness.constant, rel=1e-15)
    round_ = rodopt.load_scene(scene(section={"shape": "tube", "outer_diameter": 0.01, "inner_diameter": 0.008}))
    assert round_.rod.isotropic
    (tmp_path / "strip.yaml").write_text(json.dumps(scene()))  # JSON is YAML 1.2
    p = cli("check", "strip.yaml", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "section: rectangle, width 0.02, thickness 0.0005" in p.stdout
    assert "stiffness K = [E I1, E I2, G J] = [0.0416667, 66.6667, 0.0656163]" in p.stdout


def test_width_along_d1_orientation_probe():
    """K1 = E I1 (I1 = w t^3/12, the thin direction) resists the deflection along d2 = y,
    K2 = E I2 the deflection along d1 = x: small tip loads give P L^3 / (3 K) each way."""
    L, P = 0.3, 1e-4
    strip = sections.rectangle(0.02, 0.0005)
    for force, axis, I in (((0, P, 0), 1, strip.I1), ((P, 0, 0), 0, strip.I2)):
        e = solve_variational(rodopt.load_scene(scene(force=force, L=L))).equilibrium
        beam = P * L**3 / (3 * 2e11 * I)
        alpha = P * L**2 / (2e11 * I)
        # small-deflection theory holds to O(alpha^2); the mesh adds O(h^2)
        assert e.end_position[axis] == pytest.approx(beam, rel=alpha + 1e-4)
        assert abs(e.end_position[1 - axis]) < 1e-12 * L
    # and the same with stiffnesses given directly: K1 small bends along y
    e = solve_variational(rodopt.load_scene(scene(section=None, material=None, stiffness=[1.0, 100.0, 1.0], L=1.0,
                                                  force=(1e-3, 1e-3, 0)))).equilibrium
    assert e.end_position[1] / e.end_position[0] == pytest.approx(100.0, rel=1e-3)


def test_tapered_thickness_against_beam_theory_with_the_exact_taper():
    """A thickness halving along the rod: K1(s) = E w t(s)^3/12 is cubic, not linear. A small
    tip load's deflection P int (L - s)^2 / (E I1(s)) ds (quadrature of the exact I1) is met to
    the taper table's tolerance (plus the mesh's O(h^2)), and closer with a finer tolerance;
    a two-point linear stiffness table would be 10 % off."""
    L, P, w = 0.3, 2e-6, 0.02
    t = lambda s: 0.0005 * (1 - 0.5 * s / L)  # noqa: E731
    EI = lambda s: 2e11 * w * t(s) ** 3 / 12  # noqa: E731
    beam = quad(lambda x: P * (L - x) ** 2 / EI(x), 0, L, epsabs=0, epsrel=1e-13)[0]
    assert P * L**2 / EI(L) < 1e-4  # small deflection: the elastica's correction is O(alpha^2)
    errors = {}
    for tol in (1e-4, 1e-5):
        section = {"shape": "rectangle", "s": [0.0, L], "width": w, "thickness": [0.0005, 0.00025], "tolerance": tol}
        s = rodopt.load_scene(scene(section=section, force=(0, P, 0), elements=120))
        assert s.rod.stiffness_table_error <= tol and len(s.rod.stiffness.s) < 400
        errors[tol] = abs(solve_variational(s).equilibrium.end_position[1] / beam - 1)
        assert errors[tol] < tol + 1e-5  # 1e-5: the mesh's share at 120 elements
    assert errors[1e-5] < errors[1e-4] / 3
    linear = quad(lambda x: P * (L - x) ** 2 / (EI(0) + (EI(L) - EI(0)) * x / L), 0, L)[0]
    assert abs(linear / beam - 1) > 0.1


def test_a_section_step_is_a_jump_in_the_stiffness():
    section = {"shape": "circle", "s": [0, 0.1, 0.1, 0.3], "diameter": [0.002, 0.002, 0.001, 0.001]}
    s = rodopt.load_scene(scene(section=section))
    K = s.rod.stiffness
    assert list(K.s) == [0.0, 0.1, 0.1, 0.3]
    assert K.values[1][0] == pytest.approx(16 * K.values[2][0], rel=1e-14)


def test_result_json_has_the_stiffness_used_and_the_section():
    res = rodopt.solve(rodopt.load_scene(scene()))
    d = res.to_dict()
    rod = d["rod"]
    assert rod["stiffness"] == pytest.approx(list(rodopt.load_scene(scene()).rod.stiffness.constant))
    sec = sections.rectangle(0.02, 0.0005)
    for key in ("area", "I1", "I2", "J", "c1", "c2", "torsion_modulus"):
        assert rod["section"][key] == pytest.approx(float(getattr(sec, key)), rel=1e-15)
    assert rod["material"]["shear_modulus"] == 8e10 and rod["material"]["poissons_ratio"] == pytest.approx(0.25)
    given = rodopt.solve(rodopt.load_scene(scene(section=None, material=None, stiffness=[1, 2, 3]))).to_dict()["rod"]
    assert given["stiffness"] == [1, 2, 3] and "section" not in given


def test_sensitivities_to_section_dimensions_and_moduli():
    """d(tip)/d(thickness) by the implicit-function theorem equals central differences of
    solves; the planar deflection feels only K1 = E w t^3/12, so d/dw = (E/w) d/dE exactly and
    d/dt = (3E/t) d/dE. The chain-rule step is measured against the section (a step of 1e-3
    of the rod's length would be twice the strip's thickness)."""
    s = rodopt.load_scene(scene(force=(0, 0.05, 0)))
    res = rodopt.solve(s)
    d = res.sensitivities(["rod.section.thickness", "rod.section.width", "rod.material.youngs_modulus"]).to_dict()
    dt, dw, dE = (d[k]["end_position"][1] for k in ("rod.section.thickness", "rod.section.width", "rod.material.youngs_modulus"))
    h = 1e-8
    y = [solve_variational(s.replace("rod.section.thickness", 0.0005 + k * h)).equilibrium.end_position[1] for k in (-1, 1)]
    assert dt == pytest.approx((y[1] - y[0]) / (2 * h), rel=1e-6)
    assert dw == pytest.approx(2e11 / 0.02 * dE, rel=1e-6)
    assert dt == pytest.approx(3 * 2e11 / 0.0005 * dE, rel=1e-6)


def test_sensitivities_of_a_tapered_section_hold_its_table_points():
    """A tapered section's stiffness table has as many points as its tolerance needs, so a
    dimension changed by the chain rule's step (1e-3 of the thinnest dimension) adds or drops
    one (79 -> 80 -> 78 here) and the stencil differentiated that jump: d tip / d t(L) came out
    -18.867 against -18.837 from differences of solves at steps too small to move a point, and
    the shooting route was refused (its intervals moved). The points are held: both routes meet
    the differences to 1e-8. rod.length stretches the section's s with the rod (it was refused:
    the table no longer ended at the length)."""
    L = 0.3
    section = {"shape": "rectangle", "s": [0.0, L], "width": 0.02, "thickness": [0.0005, 0.00025]}
    raw = scene(section=section, force=(0, 0.02, 0), elements=40)
    raw["hamiltonian"] = {"enabled": True}
    s = rodopt.load_scene(raw)
    points = len(s.rod.stiffness.s)
    assert {len(s.replace("rod.section.thickness[1]", 0.00025 + k * 2.5e-7).rod.stiffness.s) for k in (-2, 1)} != {points}
    res = rodopt.solve(s)
    from rodopt.sensitivity.scalars import scene_at

    for path, h in (("rod.section.thickness[1]", 2.5e-9), ("rod.length", 1e-7)):
        e = res.sensitivities([path])[path]
        assert e.status == "computed" and e.hamiltonian_status == "computed", e.hamiltonian_message
        moved = [scene_at(s, path, float(rodopt.sensitivity.scalars.read(s, path)) + k * h) for k in (-1, 1)]
        assert all(len(m.rod.stiffness.s) == points for m in moved)  # the differences see no jump
        y = [solve_variational(m).equilibrium.end_position for m in moved]
        fd = (y[1] - y[0]) / (2 * h)
        # 5e-10 and 7e-11 measured: the differences of solves converged to Ipopt's tol over the step
        assert np.max(np.abs(e["end_position"] - fd)) < 1e-8 * np.max(np.abs(fd)), (path, e["end_position"], fd)
        assert e.comparison["verdict"] == "agree"
    # the table's tolerance is a setting of the computation (like the mesh), not a number to differentiate
    tol_scene = rodopt.load_scene({**raw, "rod": {**raw["rod"], "section": {**section, "tolerance": 1e-4}}})
    with pytest.raises(rodopt.SceneError, match="rod.section.tolerance' is a setting"):
        rodopt.solve(tol_scene.replace("hamiltonian.enabled", False)).sensitivities(["rod.section.tolerance"])
