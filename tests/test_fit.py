"""Fitting (issue 14): known numbers recovered from exact synthetic data, standard errors
that cover the truth as often as they should on noisy data, an unidentifiable pair said to
be one, inverse design of a table, bounds, bad data refused, and the fit directory."""

import json
from pathlib import Path

import numpy as np
import pytest

import rodopt
from rodopt.cli import main
from rodopt.fitting import FitData


def cantilever(N=12):
    """A 3-D cantilever: anisotropic, intrinsically twisted, loaded obliquely."""
    return {"name": "cantilever", "rod": {"length": 1.0, "stiffness": [1.0, 1.5, 0.8], "intrinsic_strains": [0.0, 0.0, 0.4]},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [1.5, 1.0, 0.3]}},
            "discretisation": {"elements": N}, "hamiltonian": {"enabled": False}, "solver": {"stability": False}}


def shape_of(raw):
    res = rodopt.solve(rodopt.load_scene(raw))
    assert res.converged
    return res.equilibrium


def test_exact_synthetic_data_recover_the_numbers():
    """Data made by the model at known numbers (points at their s, or by their closest point
    with a measured tip force) give back those numbers to 1e-6 from a start 20-40 % off,
    with standard errors of rounding size."""
    truth = {"rod.stiffness[0]": 0.7, "rod.stiffness[1]": 1.9, "rod.intrinsic_strains[2]": 0.1}
    raw = cantilever()
    target = rodopt.load_scene(raw)
    for p, v in truth.items():
        target = target.replace(p, v)
    eq = shape_of(target.raw)
    points = np.column_stack([eq.s, eq.r])[2::2]
    fit = rodopt.fit(rodopt.load_scene(raw), points, free=list(truth), check=False)
    assert fit.status == "converged", fit.message
    for p, v in truth.items():
        assert abs(fit.parameters[p] - v) < 1e-6 * abs(v), (p, fit.parameters[p])
        assert fit.standard_errors[p] < 1e-9
    assert fit.residual_rms < 1e-10

    target2 = rodopt.load_scene(raw).replace("rod.stiffness[1]", 1.3)
    eq2 = shape_of(target2.raw)
    data2 = FitData(points=eq2.r[1::2], s=np.full(len(eq2.r[1::2]), np.nan), point_weights=np.ones(len(eq2.r[1::2])),
                    end={"force": np.array([1.5, 1.0, 0.3])}, weights={"force": 1.0})
    fit = rodopt.fit(rodopt.load_scene(raw), data2, free=["rod.stiffness[1]", "ends.end.force[1]"], check=False)
    assert fit.status == "converged", fit.message
    assert abs(fit.parameters["rod.stiffness[1]"] - 1.3) < 1e-6 * 1.3
    assert abs(fit.parameters["ends.end.force[1]"] - 1.0) < 1e-6


def _polyline_distance(points, r):
    """The distance of each point from the polyline through r (written here, for the test)."""
    a, e = r[:-1], np.diff(r, axis=0)
    t = np.clip(np.einsum("mkj,kj->mk", points[:, None] - a, e) / np.sum(e * e, 1), 0, 1)
    return np.min(np.linalg.norm(points[:, None] - (a + t[..., None] * e), axis=2), axis=1)


def test_the_length_from_closest_points_including_the_tip():
    """Photographed points (no s), the last the tip, of a rod 0.85 long and stiffer than the
    scene's (0.75 long), fitted by the length alone (a misfit remains): the tip's closest point is the
    rod's end, which moves with the length. It was frozen at its old s, where the shorter
    rod's end element was continued past its end, so the Jacobian missed the end's move and
    the fit stopped short ("no step reduces the residuals" on the filament). The fitted length
    must minimise the sum of squared distances, computed here from solves on either side."""
    raw = cantilever()
    truth = rodopt.load_scene(raw).replace("rod.length", 0.85).replace("rod.stiffness[1]", 2.2)
    X = shape_of(truth.raw).r[2::2]
    scene = rodopt.load_scene(raw).replace("rod.length", 0.75)  # short of the tip: its closest point is the end
    fit = rodopt.fit(scene, X, free=["rod.length"], check=False)
    assert fit.status == "converged", fit.message
    L, h = fit.parameters["rod.length"], 1e-3
    cost = [float(np.sum(_polyline_distance(X, shape_of(scene.replace("rod.length", L + k * h).raw).r) ** 2))
            for k in (-1, 0, 1)]
    assert cost[1] == pytest.approx(fit.cost, rel=1e-9)
    slope, curvature = (cost[2] - cost[0]) / (2 * h), (cost[2] - 2 * cost[1] + cost[0]) / h**2
    assert curvature > 0 and abs(slope / curvature) < 1e-5  # the minimum, to 1e-5 in the length


def test_end_quantities_alone_determine_numbers():
    """No points at all: the measured tip frame (a quaternion, of either sign) and the clamp
    moment, in a YAML mapping with weights, give back two stiffnesses exactly."""
    raw = cantilever()
    target = rodopt.load_scene(raw).replace("rod.stiffness[1]", 1.9).replace("rod.stiffness[0]", 0.8)
    eq = shape_of(target.raw)
    data = {"end": {"frame": {"quaternion": (-eq.end_quaternion).tolist()}, "start_moment": eq.start_moment.tolist()},
            "weights": {"frame": 2.0, "start_moment": 0.5}}
    fit = rodopt.fit(rodopt.load_scene(raw), data, free=["rod.stiffness[0]", "rod.stiffness[1]"], check=False)
    assert fit.status == "converged", fit.message
    assert abs(fit.parameters["rod.stiffness[1]"] - 1.9) < 1e-6 and abs(fit.parameters["rod.stiffness[0]"] - 0.8) < 1e-6
    assert fit.data.measurements == 6


def test_noisy_data_are_covered_by_three_standard_errors():
    """100 seeded trials of Gaussian noise (sigma = 1e-3 L on each coordinate) on 10 points:
    each fit's numbers lie within three of its standard errors of the truth in at least 95 %
    of the trials (the theory: 99.7 % for each), and within one in about 68 % (between 55 %
    and 80 % of the 200 estimates). The standard errors are also held to linear least-squares
    theory computed here, sigma sqrt(diag (J^T J)^-1) with J from central differences of full
    solves (not the fit's Jacobian): their mean over the trials is that times E[s]/sigma =
    c4(28) = 0.991 to within 5 % (its sampling error is 1.3 %), and the spread of the 100
    fitted values is that within 25 % (sampling error 7 %). Standard errors 20 % too large
    passed the coverage counts alone. The fit starts at the truth (warm), as a statistician's would."""
    raw = cantilever(N=10)
    scene = rodopt.load_scene(raw)
    eq = shape_of(raw)
    exact = np.column_stack([eq.s, eq.r])[1:]
    truth = {"rod.stiffness[0]": 1.0, "rod.stiffness[1]": 1.5}
    sigma = 1e-3
    columns = []
    for p, v in truth.items():
        h = 1e-4 * v
        r = [shape_of(scene.replace(p, v + k * h).raw).r[1:] for k in (-1, 1)]
        columns.append(((r[1] - r[0]) / (2 * h)).ravel())
    J = np.column_stack(columns)
    theory = sigma * np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    rng = np.random.default_rng(20240614)
    within3 = within1 = 0
    trials = 100
    estimates, errors = [], []
    for _ in range(trials):
        pts = exact.copy()
        pts[:, 1:] += sigma * rng.normal(size=pts[:, 1:].shape)
        fit = rodopt.fit(scene, pts, free=list(truth), check=False)
        assert fit.status == "converged", fit.message
        z = [abs(fit.parameters[p] - v) / fit.standard_errors[p] for p, v in truth.items()]
        within3 += all(x <= 3 for x in z)
        within1 += sum(x <= 1 for x in z)
        estimates.append([fit.parameters[p] for p in truth])
        errors.append([fit.standard_errors[p] for p in truth])
    assert fit.stats["degrees_of_freedom"] == 3 * len(exact) - len(truth)
    assert within3 >= 95, within3
    assert 0.55 <= within1 / (2 * trials) <= 0.80, within1
    c4 = 1 - 1 / (4 * 28) - 7 / (32 * 28**2)
    assert np.all(np.abs(np.mean(errors, axis=0) / (c4 * theory) - 1) < 0.05), (np.mean(errors, axis=0), theory)
    assert np.all(np.abs(np.std(estimates, axis=0, ddof=1) / theory - 1) < 0.25), (np.std(estimates, axis=0), theory)


def test_an_unidentifiable_pair_is_reported_as_such(tmp_path, capsys):
    """A planar cantilever's shape depends on the load and the bending stiffness only through
    their ratio: freeing both gives status unidentifiable, correlation +1, no standard
    errors, the ratio named, exit status 6; the ratio itself is fitted right."""
    raw = {"name": "planar", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
           "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [2.0, 0, 0]}},
           "discretisation": {"elements": 12}, "hamiltonian": {"enabled": False}}
    target = rodopt.load_scene(raw).replace("rod.stiffness[1]", 1.3)
    eq = shape_of(target.raw)
    points = np.column_stack([eq.s, eq.r])[1:]
    fit = rodopt.fit(rodopt.load_scene(raw), points, free=["ends.end.force[0]", "rod.stiffness[1]"], check=False)
    assert fit.status == "unidentifiable", fit.message
    assert "ratio" in fit.message
    assert abs(fit.correlation["ends.end.force[0]"]["rod.stiffness[1]"] - 1.0) < 1e-9
    assert fit.standard_errors["ends.end.force[0]"] is None and fit.standard_errors["rod.stiffness[1]"] is None
    ratio = fit.parameters["ends.end.force[0]"] / fit.parameters["rod.stiffness[1]"]
    assert abs(ratio - 2.0 / 1.3) < 1e-6

    csv = tmp_path / "points.csv"
    np.savetxt(csv, points, delimiter=",", header="s,x,y,z", comments="")
    from ruamel.yaml import YAML

    YAML().dump(raw, (tmp_path / "planar.yaml").open("w"))
    rc = main(["fit", str(tmp_path / "planar.yaml"), "--data", str(csv), "--free", "ends.end.force[0]",
               "--free", "rod.stiffness[1]", "--out", str(tmp_path / "fit"), "--no-check", "--quiet"])
    assert rc == 6
    written = json.loads((tmp_path / "fit" / "fit.json").read_text())
    assert written["status"] == "unidentifiable" and written["unidentifiable"][0]["combination"]
    assert "Not identifiable" in (tmp_path / "fit" / "report.md").read_text()


def _curved(values, N=16):
    """A rod clamped at its foot, unloaded, with a table of intrinsic curvature u1^ at five
    breakpoints: its shape is the target of inverse design."""
    s = [0.0, 0.25, 0.5, 0.75, 1.0]
    return {"name": "curved", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0],
                                      "intrinsic_strains": {"s": s, "values": [[v, 0.0, 0.0] for v in values]}},
            "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}, "end": {"force": [0.0, 0.3, 0.0]}},
            "discretisation": {"elements": N}, "hamiltonian": {"enabled": False}, "solver": {"stability": False}}


def test_inverse_design_of_an_intrinsic_curvature_table():
    """Free the table's first component at every breakpoint ([*]) and fit to a target shape:
    the table that made the target comes back to 1e-6. With smoothness the table is
    smoother (its roughness falls as the weight grows) at the price of a larger residual."""
    truth = [1.0, 2.0, 0.5, -0.5, 1.5]
    target = shape_of(_curved(truth))
    points = np.column_stack([target.s, target.r])[1:]
    start = rodopt.load_scene(_curved([0.0] * 5))
    free = ["rod.intrinsic_strains.values[*][0]"]
    fit = rodopt.fit(start, points, free=free, check=False)
    assert fit.status == "converged", fit.message
    got = [fit.parameters[f"rod.intrinsic_strains.values[{i}][0]"] for i in range(5)]
    assert np.max(np.abs(np.subtract(got, truth))) < 1e-6, got
    roughness, rms = [], []
    for w in (1e-4, 1e-2):
        f = rodopt.fit(start, points, free=free, smooth=w, check=False)
        assert f.status == "converged", f.message
        v = np.array([f.parameters[f"rod.intrinsic_strains.values[{i}][0]"] for i in range(5)])
        roughness.append(float(np.sum(np.diff(v) ** 2)))
        rms.append(f.residual_rms)
    assert roughness[1] < roughness[0] < float(np.sum(np.diff(truth) ** 2))
    assert rms[1] > rms[0] > 1e-9


def test_bounds_hold_a_number_at_its_bound():
    """With the truth outside the bounds the fitted number stops at the bound, said so."""
    raw = cantilever()
    eq = shape_of(rodopt.load_scene(raw).replace("rod.stiffness[1]", 1.9).raw)
    points = np.column_stack([eq.s, eq.r])[1:]
    fit = rodopt.fit(rodopt.load_scene(raw), points, free=["rod.stiffness[1]", "rod.stiffness[0]"],
                     bounds={"rod.stiffness[1]": (None, 1.7)}, check=False)
    assert fit.status == "converged", fit.message
    assert fit.parameters["rod.stiffness[1]"] == 1.7
    assert fit.at_bounds == ["rod.stiffness[1]"] and "bound" in fit.message


@pytest.fixture
def fit_files(tmp_path):
    from ruamel.yaml import YAML

    raw = cantilever()
    raw["render"] = {"enabled": False}
    raw["hamiltonian"] = {"enabled": True}
    YAML().dump(raw, (tmp_path / "scene.yaml").open("w"))
    eq = shape_of(rodopt.load_scene(raw).replace("rod.stiffness[1]", 1.8).raw)
    rows = np.column_stack([eq.s, eq.r])[1::2]
    np.savetxt(tmp_path / "points.csv", rows, delimiter=",", header="s,x,y,z", comments="")
    np.savetxt(tmp_path / "xyz.csv", rows[:, 1:], delimiter=",")
    (tmp_path / "data.yaml").write_text("points: xyz.csv\nend:\n  position: [%r, %r, %r]\nweights: {position: 4}\n"
                                        % tuple(map(float, eq.r[-1])))
    return tmp_path


def test_rodopt_fit_writes_the_fit_directory(fit_files, capsys):
    """rodopt fit: fit.json (status, parameters, standard_errors, correlation, residual_rms),
    fitted.yaml (which loads and solves to the fitted shape), solution.npz, fit.png and the
    report; the data as a YAML of points by closest point plus a measured tip position."""
    d = fit_files
    rc = main(["fit", str(d / "scene.yaml"), "--data", str(d / "data.yaml"), "--free", "rod.stiffness[1]",
               "--bounds", "rod.stiffness[1]=0.5:3", "--out", str(d / "fit")])
    assert rc == 0
    out = capsys.readouterr().out
    assert "rod.stiffness[1] = 1.8" in out
    fit = json.loads((d / "fit" / "fit.json").read_text())
    for key in ("status", "parameters", "standard_errors", "correlation", "residual_rms", "method", "data",
                "stability", "cross_check"):
        assert key in fit, key
    assert abs(fit["parameters"]["rod.stiffness[1]"] - 1.8) < 1e-6
    assert fit["data"]["points_with_s"] == 0 and fit["data"]["end"] == ["position"]
    assert fit["cross_check"] == "agree"
    for name in ("fitted.yaml", "solution.npz", "initial.npz", "fit.png", "report.html", "report.md"):
        assert (d / "fit" / name).is_file(), name
    again = rodopt.load_scene(d / "fit" / "fitted.yaml")
    assert again.rod.stiffness.constant[1] == fit["parameters"]["rod.stiffness[1]"]
    assert (d / "fit" / "fit.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args, why", [
    (["--free", "rod.stiffness[1]", "--free", "rod.stiffness[0]", "--free", "ends.end.force[0]",
      "--free", "ends.end.force[1]", "--data", "one.csv"], "cannot determine 4 free numbers"),
    (["--free", "rod.stiffness[1]", "--data", "nan.csv"], "finite number"),
    (["--free", "rod.stiffness[1]", "--data", "outside.csv"], "outside the rod"),
    (["--free", "rod.stiffnes[1]", "--data", "points.csv"], "not a key of the scene"),
    (["--free", "ends.end", "--data", "points.csv"], "not one number"),
    (["--free", "discretisation.elements", "--data", "points.csv"], "setting"),
    (["--free", "rod.stiffness[1]", "--free", "rod.stiffness[1]", "--data", "points.csv"], "twice"),
    (["--free", "rod.stiffness[1]", "--bounds", "rod.stiffness[1]=2:1", "--data", "points.csv"], "not below"),
    (["--free", "rod.stiffness[1]", "--bounds", "rod.stiffness[0]=0:1", "--data", "points.csv"], "not a free number"),
    (["--free", "rod.stiffness[1]", "--bounds", "rod.stiffness[1]=x", "--data", "points.csv"], "PATH=LO:HI"),
    (["--free", "rod.stiffness[1]", "--smooth", "1", "--data", "points.csv"], "--smooth: smoothness applies to freed table"),
    (["--free", "rod.stiffness[1]", "--smooth", "-1", "--data", "points.csv"], "--smooth: expected a weight >= 0"),
    (["--free", "rod.stiffness[1]", "--smooth", "nan", "--data", "points.csv"], "--smooth: expected a weight >= 0"),
    (["--free", "rod.stiffness[1]", "--data", "badcol.csv"], "unknown column"),
    (["--free", "rod.stiffness[1]", "--data", "missing.csv"], "cannot read"),
    (["--free", "rod.stiffness[1]", "--data", "bad.yaml"], "unknown quantity"),
])
def test_bad_data_is_one_line_exit_2_and_nothing_written(fit_files, capsys, args, why):
    d = fit_files
    (d / "one.csv").write_text("0.5, 0.1, 0.0, 0.8\n")
    (d / "nan.csv").write_text("s,x,y,z\n0.5,0.1,nan,0.8\n1.0,0.2,0.0,0.9\n")
    (d / "outside.csv").write_text("s,x,y,z\n0.5,0.1,0.0,0.8\n1.5,0.2,0.0,0.9\n")
    (d / "badcol.csv").write_text("s,x,y,w\n0.5,0.1,0.0,0.8\n")
    (d / "bad.yaml").write_text("points: points.csv\nend:\n  tip: [0, 0, 1]\n")
    argv = ["fit", str(d / "scene.yaml")] + [str(d / a) if a.endswith((".csv", ".yaml")) else a for a in args]
    rc = main(argv + ["--out", str(d / "out")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert why in err and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert not (d / "out").exists()


FITS = Path(__file__).resolve().parents[1] / "configs" / "fit"


def test_every_fit_config_is_pinned_here():
    pinned = {name[len("test_config_fit_"):].replace("_", "-") for name in globals() if name.startswith("test_config_fit_")}
    assert {p.stem for p in FITS.glob("*.yaml") if not p.stem.endswith("-data")} <= pinned


def test_config_fit_filament():
    """The photographed filament: its bending stiffness, 5e-3 N m^2 in the model that made
    the data, is found within three standard errors, the standard error is what 0.5 mm of
    noise on 25 points and a tip measured to 0.25 mm allow, and the fitted equilibrium is
    stable and confirmed by the shooting."""
    fit = rodopt.fit(FITS / "filament.yaml", FITS / "filament-data.yaml", free=["rod.stiffness[1]"])
    assert fit.status == "converged", fit.message
    EI, se = fit.parameters["rod.stiffness[1]"], fit.standard_errors["rod.stiffness[1]"]
    assert abs(EI - 5e-3) < 3 * se
    assert 6e-6 < se < 1.2e-5  # 8.5e-6 (0.17 %)
    assert 4e-4 < fit.residual_rms < 8e-4  # the noise, 0.5 mm on each of three coordinates
    assert fit.checks["stability"]["stable"] and fit.checks["cross_check"] == "agree"


def test_config_fit_hook():
    """Inverse design of the hook: the intrinsic curvature table that bends an unloaded rod
    onto a straight shank and an arc of radius 0.2 has u2^ ~ 5 = 1/0.2 along the arc and
    ~0 along the shank (the table's linear pieces cannot jump at s = 0.4: the misfit is
    there), with every target point within 1 % of the length."""
    fit = rodopt.fit(FITS / "hook.yaml", FITS / "hook-target.csv", free=["rod.intrinsic_strains.values[*][1]"],
                     smooth=1e-5, check=False)
    assert fit.status == "converged", fit.message
    u = [fit.parameters[f"rod.intrinsic_strains.values[{i}][1]"] for i in range(6)]
    assert abs(u[0]) < 0.6 and abs(u[1]) < 0.6
    assert all(abs(v - 5.0) < 0.25 for v in u[4:])
    assert np.max(fit.distances) < 0.01
