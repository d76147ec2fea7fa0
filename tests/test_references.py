"""The reference: section: closed forms checked against the scene, and against the solver."""

import numpy as np
import pytest
from conftest import cantilever, clamped_clamped, pinned_pinned

from rodopt.scene.reference import MEASURES, reference_solution
from rodopt.study.reference_errors import reference_errors
from rodopt.scene import SceneError, build_scene
from rodopt.variational.elements import ORDER
from rodopt.variational.solve import solve_variational

HELIX = {
    "rod": {"length": 3.0, "stiffness": [1.0, 1.3, 0.8], "intrinsic_strains": [2.0, 0.0, 1.5]},
    "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"}},
}


def with_ref(mapping, ref, **changes):
    out = dict(mapping, reference=ref)
    out.update(changes)
    return out


def refused(mapping):
    with pytest.raises(SceneError) as e:
        build_scene(mapping)
    return e.value


def test_no_section_no_reference():
    assert build_scene(cantilever(2.0)).reference is None
    assert reference_solution(build_scene(cantilever(2.0))) is None


@pytest.mark.parametrize(
    "mapping, path, words",
    [
        (with_ref(cantilever(3.0), {"kind": "bisshopp-drucker", "alpha": 2.0}), "reference.alpha", "alpha = P L^2/K = 3"),
        (with_ref(clamped_clamped(0.7), {"kind": "bisshopp-drucker"}), "reference", "free end"),
        (with_ref(pinned_pinned(0.7), {"kind": "bisshopp-drucker"}), "reference", "clamped start"),
        (with_ref(clamped_clamped(0.7), {"kind": "elastica", "ends": "clamped", "distance": 0.6}), "reference.distance", "0.7"),
        (with_ref(clamped_clamped(0.7), {"kind": "elastica", "ends": "pinned"}), "reference.ends", "rotations free"),
        (with_ref(pinned_pinned(0.7), {"kind": "elastica", "ends": "clamped"}), "reference.ends", "ends.end.rotation"),
        (with_ref(cantilever(1.0), {"kind": "elastica", "ends": "clamped"}), "reference", "both end positions"),
        (with_ref(cantilever(1.0), {"kind": "natural-helix"}), "reference", "unloaded"),
        (with_ref(cantilever(1.0), {"kind": "bisshopp-drucker", "ends": "clamped"}), "reference", "does not apply"),
        (with_ref(cantilever(1.0), {"kind": "bisshopp-druker"}), "reference.kind", "bisshopp-drucker"),
        (with_ref(cantilever(1.0), {"kind": "bisshopp-drucker", "alpah": 1}), "reference.alpah", "did you mean 'alpha'"),
        (with_ref(clamped_clamped(0.7), {"kind": "elastica"}), "reference", "ends: clamped"),
    ],
)
def test_a_reference_that_does_not_match_the_scene_is_refused(mapping, path, words):
    err = refused(mapping)
    assert err.path == path, str(err)
    assert words in str(err), str(err)


def test_tip_force_must_be_perpendicular_to_the_clamp():
    m = cantilever(1.0)
    m["ends"]["end"]["force"] = [1.0, 0.0, 0.2]
    err = refused(with_ref(m, {"kind": "bisshopp-drucker"}))
    assert "perpendicular" in str(err)


def test_reference_follows_a_rotated_clamp():
    """The closed form is placed in the clamp's frame: a rotated, shifted cantilever has the
    same errors as the canonical one."""
    base = build_scene(with_ref(cantilever(2.0, elements=60), {"kind": "bisshopp-drucker", "alpha": 2.0}))
    q = np.array([0.3, -0.2, 0.5, 0.7])
    q /= np.linalg.norm(q)
    from rodopt.geometry import quaternion as quat

    D = quat.directors(q)
    m = cantilever(2.0, elements=60)
    m["ends"]["start"] = {"position": [0.1, -0.4, 2.0], "rotation": {"quaternion": q.tolist()}}
    m["ends"]["end"]["force"] = (2.0 * D[:, 0]).tolist()
    rotated = build_scene(with_ref(m, {"kind": "bisshopp-drucker"}))
    a = reference_errors(solve_variational(base).equilibrium, reference_solution(base))
    b = reference_errors(solve_variational(rotated).equilibrium, reference_solution(rotated))
    for k in a:
        assert b[k] == pytest.approx(a[k], rel=1e-5, abs=1e-12)


@pytest.mark.parametrize(
    "mapping, ref, measures",
    [
        (cantilever(3.0), {"kind": "bisshopp-drucker", "alpha": 3}, {"moment", "position", "frame", "energy"}),
        (clamped_clamped(0.7), {"kind": "elastica", "ends": "clamped", "distance": 0.7}, {"force", "moment", "energy"}),
        (pinned_pinned(0.7), {"kind": "elastica", "ends": "pinned", "distance": 0.7}, {"force", "frame", "energy"}),
        (HELIX, {"kind": "natural-helix"}, {"position", "frame"}),
    ],
)
def test_every_measure_converges_to_its_closed_form_at_the_declared_order(mapping, ref, measures):
    """Errors against the closed forms (including the energies and tip values derived in
    rodopt.references) fall as h^2: a wrong closed form would leave an error floor."""
    Ns = np.array([100, 200, 400])
    errs = []
    for N in Ns:
        scene = build_scene(with_ref(mapping, ref, discretisation={"elements": int(N)}))
        exact = reference_solution(scene)
        assert set(exact.measures) == measures and set(exact.measures) <= set(MEASURES)
        r = solve_variational(scene)
        assert r.converged
        errs.append(reference_errors(r.equilibrium, exact))
    for k in measures:
        e = np.array([x[k] for x in errs])
        slope = -np.polyfit(np.log(Ns), np.log(e), 1)[0]
        assert slope == pytest.approx(ORDER, abs=0.05), (k, e)


def test_a_closed_form_imports_only_its_own_module():
    """rodopt.references loads each closed form on first use: the summary's helix frames do
    not import the elliptic functions' scipy.special; every name of __all__ still resolves,
    and an unknown one is an AttributeError."""
    import subprocess
    import sys

    code = ("import sys\n"
            "from rodopt.references import helix_frames\n"
            "assert 'scipy.special' not in sys.modules, 'scipy.special imported'\n"
            "import rodopt.references as R\n"
            "assert all(callable(getattr(R, name)) for name in R.__all__)\n"
            "assert 'scipy.special' in sys.modules\n"
            "try:\n    R.nothing\nexcept AttributeError:\n    pass\nelse:\n    raise SystemExit('no AttributeError')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
