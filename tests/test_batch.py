"""rodopt.solve_many and rodopt batch: grids, checks, failures as rows, resume, and the same
table in-process, on a LocalCluster and through a scheduler and workers started here."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import rodopt
from rodopt.batch.points import grid, parse_axis, samples
from rodopt.references import bisshopp_drucker
from rodopt.scene.errors import SceneError

ROOT = Path(__file__).resolve().parents[1]
LOADS = list(np.linspace(0.5, 3.0, 6))
# a column's straight state loses stability at Euler's load pi^2 K / (4 L^2) (cantilever)
EULER = np.pi**2 / 4
# what differs between identical batches run in different places
PLACE = ["seconds", "worker", "saved"]


def cantilever(N=16, **extra):
    return rodopt.load_scene({"name": "cantilever", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
                              "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                       "end": {"force": [1.0, 0, 0]}},
                              "discretisation": {"elements": N}, **extra})


def column(N=20):
    return rodopt.load_scene({"name": "column", "rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
                              "ends": {"start": {"position": [0, 0, 0], "rotation": "identity"},
                                       "end": {"force": [0, 0, -1.0]}},
                              "discretisation": {"elements": N}})


def env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
                MPLBACKEND="Agg")


def same_table(a, b):
    cols = [c for c in a.columns if c not in PLACE]
    pd.testing.assert_frame_equal(a[cols].reset_index(drop=True), b[cols].reset_index(drop=True), check_exact=False,
                                  rtol=1e-12, atol=1e-13)


# -- points -------------------------------------------------------------------------------


def test_grid_order_lines_and_chunks():
    p = grid({"a": [1, 2], "b": [10, 20, 30]})
    assert p.values.tolist() == [[1, 10], [1, 20], [1, 30], [2, 10], [2, 20], [2, 30]]  # the last fastest
    assert p.chunks(2) == [[0, 1], [2], [3, 4], [5]]  # never across a line
    assert p.chunks(25) == [[0, 1, 2], [3, 4, 5]]
    z = grid({"a": [1, 2, 3], "b": [4, 5, 6]}, grid=False)
    assert z.values.tolist() == [[1, 4], [2, 5], [3, 6]] and z.chunks(2) == [[0, 1], [2]]
    with pytest.raises(SceneError, match="as many values"):
        grid({"a": [1, 2], "b": [1]}, grid=False)
    s = samples(pd.DataFrame({"x": [0.1, 0.2]}))
    assert s.paths == ("x",) and len(s) == 2
    assert parse_axis("ends.end.force[0]=0:1:5")[1].tolist() == [0, 0.25, 0.5, 0.75, 1.0]
    assert parse_axis("rod.length=1,2.5")[1].tolist() == [1.0, 2.5]
    for bad in ("ends.end.force[0]", "x=1:2", "x=1:2:0", "x=a,b", "x=1:2:3.5", "1x=1,2"):
        with pytest.raises(SceneError, match="--grid"):
            parse_axis(bad)


# -- in-process ---------------------------------------------------------------------------


def test_in_process_grid_agrees_with_single_solves_and_the_closed_form():
    scene = cantilever(N=32)
    batch = rodopt.solve_many(scene, {"ends.end.force[0]": LOADS}, checks="label", chunk=3)
    t = batch.table
    assert list(t.columns[:3]) == ["index", "ends.end.force[0]", "status"]
    for c in ("energy", "force_x", "force_y", "force_z", "end_x", "end_y", "end_z", "start_moment_x",
              "start_moment_y", "start_moment_z", "stable", "cross_check", "error_force", "seconds", "worker"):
        assert c in t.columns
    assert (t.status == "converged").all() and t.stable.all() and (t.cross_check == "not run").all()
    assert t.start.tolist() == ["cold", "warm", "warm", "cold", "warm", "warm"]  # chunks of 3 along the line
    assert (t.worker == "in-process").all()
    for i, P in enumerate(LOADS):
        # warm starts change the path, not the answer: the same solution as a solve on its own
        alone = rodopt.solve(scene.replace("ends.end.force[0]", P).replace("hamiltonian.enabled", False))
        assert t.end_x[i] == pytest.approx(alone.equilibrium.end_position[0], abs=1e-9)
        assert t.start_moment_y[i] == pytest.approx(alone.equilibrium.start_moment[1], abs=1e-8)
        # and the physics: Bisshopp-Drucker's tip deflection, to the O(h^2) of 32 elements
        exact = bisshopp_drucker(P)["delta_over_L"]
        assert abs(t.end_x[i] - exact) < 2e-3 * exact
        assert t.force_x[i] == pytest.approx(P) and t.start_moment_y[i] == pytest.approx(P * t.end_z[i], rel=1e-9)
    r = batch.results[2]
    assert r.equilibrium.end_position[0] == t.end_x[2]
    assert len(batch.failed) == 0


def test_a_scale_free_family_over_eight_decades_of_stiffness():
    """Bending stiffness and load scaled together (F L^2 / K = 1.5 throughout): one elastica in
    every row, whatever the units; the warm points keep the unit system of their chunk's first
    point (K0 = 1, where the last point's own would be 1e-8), and still land on it."""
    K = [1.0, 1e-2, 1e-4, 1e-6, 1e-8]
    for model in ("spatial", "auto"):  # auto: the planar model, warm points by the planar Newton
        b = rodopt.solve_many(cantilever(N=16, solver={"model": model}),
                              {"rod.stiffness[1]": K, "ends.end.force[0]": [1.5 * k for k in K]}, grid=False,
                              checks="label")
        t = b.table
        assert (t.status == "converged").all() and t.stable.all() and t.start.tolist()[1:] == ["warm"] * 4
        np.testing.assert_allclose(t.end_x, t.end_x[0], rtol=1e-9)
        assert abs(t.end_x[0] - bisshopp_drucker(1.5)["delta_over_L"]) < 2e-3 * t.end_x[0]  # O(h^2) of 16 elements
        np.testing.assert_allclose(t.start_moment_y, 1.5 * np.array(K) * t.end_z, rtol=1e-8)  # m(0) = F z(L)
        if model == "spatial":
            assert b.results[4].variational.scales.stiffness == b.results[0].variational.scales.stiffness == 1.0
        else:
            assert [b.results[i].variational.model for i in range(5)] == ["planar"] * 5


def test_stability_label_changes_at_eulers_load():
    """The straight column under an axial load: stable below pi^2 K/(4 L^2), Morse index 2
    (one buckling mode in each plane) above it; the label by inertia alone says so, and the
    full check at the same points agrees."""
    loads = [0.97 * EULER, 0.99 * EULER, 1.01 * EULER, 1.03 * EULER]
    b = rodopt.solve_many(column(), {"ends.end.force[2]": [-P for P in loads]}, checks="label")
    assert b.table.stable.tolist() == [True, True, False, False]
    assert b.table.negative_eigenvalues.tolist() == [0, 0, 2, 2]
    full = rodopt.solve_many(column(), {"ends.end.force[2]": [-P for P in loads]}, checks="all")
    assert full.table.negative_eigenvalues.tolist() == [0, 0, 2, 2]
    assert (full.table.cross_check == "agree").all()


def test_checks_levels_and_auto():
    scene = cantilever(N=12)
    loads = list(np.linspace(0.5, 2.0, 8))
    auto = rodopt.solve_many(scene, {"ends.end.force[0]": loads}, save="none")
    full = auto.table.checks == "all"
    assert full.sum() == 5 and full[0] and full[7]  # five points spread over the batch, the ends included
    assert (auto.table.cross_check[full] == "agree").all() and (auto.table.cross_check[~full] == "not run").all()
    assert auto.table.stable.notna().all()
    assert all(r is None for r in auto.results)
    none = rodopt.solve_many(scene, {"ends.end.force[0]": loads[:3]}, checks="none")
    assert none.table.stable.isna().all()
    every = rodopt.solve_many(scene, {"ends.end.force[0]": loads[:5]}, checks={"level": "none", "cross_check": 2})
    assert every.table.checks.tolist() == ["all", "none", "all", "none", "all"]
    with pytest.raises(SceneError, match="checks"):
        rodopt.solve_many(scene, {"ends.end.force[0]": loads}, checks="most")


def test_failed_and_invalid_points_are_rows_not_the_end_of_the_batch():
    scene = cantilever(N=12, solver={"max_iter": 1000})
    # one Ipopt iteration cannot reach a load three times the last one (nor from the scene's guess)
    b = rodopt.solve_many(scene, {"ends.end.force[0]": [1.0, 3.0, 1.5], "solver.max_iter": [1000, 1, 1000]},
                          grid=False, checks="label")
    assert b.table.status.tolist() == ["converged", "failed", "converged"]
    row = b.failed.iloc[0]
    assert row.solver_status == "Maximum_Iterations_Exceeded" and "max_iter" in row.message
    assert pd.isna(row.stable) and b.status == "failed" and "1 failed" in b.headline()
    assert not b.results[1].converged  # the last iterate is kept for diagnosis
    # values the schema refuses between valid ends of the range (the ends of a rod of length 1
    # held 1.13 apart): a row, with the key and why
    arch = rodopt.load_scene({"rod": {"length": 1.0, "stiffness": [1.0, 1.0, 1.0]},
                              "ends": {"start": {"position": [0, 0, 0]}, "end": {"position": [0.0, 0, 0.9]}},
                              "discretisation": {"elements": 12}})
    z = rodopt.solve_many(arch, {"ends.end.position[0]": [0.0, 0.8, 0.9], "ends.end.position[2]": [0.9, 0.8, 0.3]},
                          grid=False, checks="none")
    assert z.table.status.tolist() == ["converged", "invalid", "converged"]
    assert "ends" in z.table.message[1] and np.isnan(z.table.energy[1])


def test_bad_input_is_refused_before_any_solve(tmp_path):
    scene = cantilever(N=12)
    with pytest.raises(SceneError, match="not a key of the scene"):
        rodopt.solve_many(scene, {"ends.end.moment[0]": [1.0]})
    with pytest.raises(SceneError, match=r"at point .*rod.stiffness\[0\] = -1"):
        rodopt.solve_many(scene, {"rod.stiffness[0]": [1.0, -1.0]})
    with pytest.raises(SceneError, match="save"):
        rodopt.solve_many(scene, {"ends.end.force[0]": [1.0]}, save="some")
    assert not any(tmp_path.iterdir())


def test_no_dask_import_in_process():
    code = ("import sys, rodopt\n"
            "s = rodopt.load_scene({'rod': {'length': 1.0, 'stiffness': [1, 1, 1]}, 'ends': {'start': {'position': "
            "[0, 0, 0], 'rotation': 'identity'}, 'end': {'force': [1.0, 0, 0]}}, 'discretisation': {'elements': 8}})\n"
            "b = rodopt.solve_many(s, {'ends.end.force[0]': [0.5, 1.0]}, checks='label')\n"
            "assert (b.table.status == 'converged').all()\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env(), timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# -- the directory: saved points, resume --------------------------------------------------


def test_results_on_disk_and_resume_after_an_interruption(tmp_path):
    scene = cantilever(N=12)
    params = {"rod.stiffness[1]": [1.0, 2.0], "ends.end.force[0]": list(np.linspace(0.5, 2.0, 5))}
    whole = rodopt.solve_many(scene, params, checks="label", chunk=2, out=tmp_path / "whole")
    assert (tmp_path / "whole" / "results.csv").is_file() and (tmp_path / "whole" / "results.parquet").is_file()
    assert whole.table.saved.str.startswith("points/").all()
    loaded = whole.results[7]  # read back from points/00007
    assert loaded.equilibrium.end_position[0] == whole.table.end_x[7]
    assert loaded.variational.stability.stable == whole.table.stable[7]
    on_disk = pd.read_parquet(tmp_path / "whole" / "results.parquet")
    same_table(on_disk, whole.table)
    csv = pd.read_csv(tmp_path / "whole" / "results.csv")
    np.testing.assert_array_equal(csv.end_x.to_numpy(), whole.table.end_x.to_numpy())  # 17 digits: exact

    out = tmp_path / "cut"
    seen = []

    def stop_at_seven(p):
        seen.append(p.done)
        if p.done == 7:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        rodopt.solve_many(scene, params, checks="label", chunk=2, out=out, progress=stop_at_seven)
    journal = (out / "rows.jsonl").read_text().splitlines()
    # lines of 5 in chunks [0, 1], [2, 3], [4], [5, 6], ...: the fourth was cut short and is not on disk
    assert len(journal) == 3
    assert len(pd.read_csv(out / "results.csv")) == 5  # the table on disk is the journal's, never partial
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    with open(out / "rows.jsonl", "a") as f:
        f.write('{"rows": [{"index": 9, "sta')  # a line cut short by a kill
    solved = []
    again = rodopt.solve_many(scene, params, checks="label", chunk=2, out=out, progress=lambda p: solved.append(p))
    assert again.resumed == 5 and solved[-1].solved_now == 5 and solved[-1].done == 10
    assert sorted(again.table["index"]) == list(range(10))  # every point once
    same_table(again.table, whole.table)
    assert len(pd.read_parquet(out / "results.parquet")) == 10
    # nothing left to do: a third run solves nothing and loses nothing
    third = rodopt.solve_many(scene, params, checks="label", chunk=2, out=out)
    assert third.resumed == 10
    same_table(third.table, whole.table)
    # another batch in the same directory is refused, not mixed in
    from rodopt.io.rundir import OutputError

    with pytest.raises(OutputError, match="holds another batch"):
        rodopt.solve_many(scene, {"ends.end.force[0]": [1.0]}, out=out)


def test_a_killed_batch_leaves_whole_tables_and_resumes(tmp_path):
    """SIGKILL in the middle of the command: what is on disk stays readable, and the same
    command again gives every point once, as an uninterrupted batch does."""
    import signal

    scene = tmp_path / "c.yaml"
    scene.write_text("rod: {length: 1.0, stiffness: [1, 1, 1]}\n"
                     "ends: {start: {position: [0, 0, 0], rotation: identity}, end: {force: [1.0, 0, 0]}}\n"
                     "discretisation: {elements: 6}\n")
    out = tmp_path / "b"
    cmd = [sys.executable, "-m", "rodopt", "batch", str(scene), "--grid", "ends.end.force[0]=0.1:3:150", "--chunk", "1",
           "--checks", "none", "--save", "none", "--no-report", "--quiet", "--out", str(out)]
    proc = subprocess.Popen(cmd, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = out / "rows.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.exists() and journal.read_bytes().count(b"\n") >= 3:
            break
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL  # killed, not finished
    done = journal.read_bytes().count(b"\n")
    assert 3 <= done < 150
    if (out / "results.csv").exists():  # a table from a moment before: whole, never half-written
        assert len(pd.read_csv(out / "results.csv")) <= done
    again = subprocess.run(cmd, env=env(), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    t = pd.read_csv(out / "results.csv")
    assert t["index"].tolist() == list(range(150)) and (t.status == "converged").all()
    assert json.loads((out / "summary.json").read_text())["resumed_points"] >= done
    whole = rodopt.solve_many(rodopt.load_scene(str(scene)), {"ends.end.force[0]": np.linspace(0.1, 3, 150)},
                              checks="none", chunk=1, save="none")
    np.testing.assert_array_equal(t.end_x.to_numpy(), whole.table.end_x.to_numpy())


# -- Dask: local workers and an external scheduler ---------------------------------------


GRID = {"rod.stiffness[1]": [1.0, 1.5], "ends.end.force[0]": list(np.linspace(0.5, 2.5, 4))}
CHECKS = {"level": "label", "cross_check": [0, 7]}  # the cross-check and second opinion on two points


@pytest.fixture(scope="module")
def reference_table():
    return rodopt.solve_many(cantilever(N=10), GRID, checks=CHECKS, chunk=3).table


def test_local_cluster_of_two_workers_gives_the_same_table(reference_table):
    b = rodopt.solve_many(cantilever(N=10), GRID, checks=CHECKS, chunk=3, workers=2)
    same_table(b.table, reference_table)
    assert set(b.table.worker) <= {"0", "1"}
    assert b.results[5].equilibrium.end_position[0] == b.table.end_x[5]  # shipped back as saved data


@pytest.fixture
def external_cluster(tmp_path):
    """A scheduler and one worker started as separate processes, as on a cluster."""
    sf = tmp_path / "scheduler.json"
    common = {"env": env(), "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sf)], **common)]
    try:
        deadline = time.monotonic() + 120
        while not sf.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sf.read_text())["address"]
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                                       "--no-dashboard", "--name", "external-0", "--death-timeout", "60"], **common))
        from distributed import Client

        with Client(address, timeout="60s") as c:
            c.wait_for_workers(1, timeout=120)
        yield address
        with Client(address, timeout="30s") as c:
            c.shutdown()  # the scheduler and its worker, cleanly
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_external_scheduler_and_worker_give_the_same_table(external_cluster, reference_table, tmp_path):
    b = rodopt.solve_many(cantilever(N=10), GRID, checks=CHECKS, chunk=3, scheduler=external_cluster,
                          out=tmp_path / "ext")
    same_table(b.table, reference_table)
    assert set(b.table.worker) == {"external-0"}
    assert (tmp_path / "ext" / "points" / "00005" / "solution.npz").is_file()  # written here, not by the worker


# -- the command line ---------------------------------------------------------------------


def test_batch_command(tmp_path):
    scene = tmp_path / "c.yaml"
    scene.write_text("rod: {length: 1.0, stiffness: [1, 1, 1]}\n"
                     "ends: {start: {position: [0, 0, 0], rotation: identity}, end: {force: [1.0, 0, 0]}}\n"
                     "discretisation: {elements: 10}\n")
    out = tmp_path / "b"
    cmd = [sys.executable, "-m", "rodopt", "batch", str(scene), "--grid", "ends.end.force[0]=0.5:2:4",
           "--grid", "rod.stiffness[0]=1,2", "--checks", "label", "--out", str(out), "--save", "failed"]
    run = subprocess.run(cmd, capture_output=True, text=True, env=env(), timeout=300)
    assert run.returncode == 0, run.stderr
    assert "all 8 points converged" in run.stdout.splitlines()[0]
    assert "points," in run.stderr and "left" in run.stderr  # the progress bar
    t = pd.read_csv(out / "results.csv")
    assert len(t) == 8 and list(t.columns[1:3]) == ["ends.end.force[0]", "rod.stiffness[0]"]
    html = (out / "report.html").read_text()
    assert "data:image/png;base64" in html and "Failures" in html
    assert not (out / "points").exists()  # --save failed: nothing failed
    again = subprocess.run(cmd + ["--quiet"], capture_output=True, text=True, env=env(), timeout=300)
    assert again.returncode == 0 and again.stderr == "" and again.stdout == ""
    assert len(pd.read_csv(out / "results.csv")) == 8
    bad = subprocess.run([sys.executable, "-m", "rodopt", "batch", str(scene), "--grid", "ends.end.force[0]=1:2",
                          "--out", str(tmp_path / "x")], capture_output=True, text=True, env=env(), timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "--grid" in bad.stderr
    assert not (tmp_path / "x").exists()
    nowhere = subprocess.run(cmd[:-6] + ["--scheduler", "nowhere://x", "--out", str(tmp_path / "y")],
                             capture_output=True, text=True, env=env(), timeout=300)
    assert nowhere.returncode == 2 and "--scheduler nowhere://x" in nowhere.stderr
    assert len(nowhere.stderr.strip().splitlines()) == 1


# -- studies and several sweeps on workers -------------------------------------------------


@pytest.fixture(scope="module")
def two_workers():
    from rodopt.cluster import cluster

    with cluster(workers=2) as client:
        yield client


def test_study_meshes_on_workers_give_the_in_process_errors(two_workers):
    from rodopt.study import run_study

    scene = rodopt.load_scene(str(ROOT / "configs" / "cantilever.yaml"))
    here = run_study(scene, elements=(8, 16, 32), repeats=1, hamiltonian=False)
    there = run_study(scene, elements=(8, 16, 32), repeats=1, hamiltonian=False, client=two_workers)
    assert there.ran_on == "2 Dask workers" and "each mesh on its worker" in there.to_dict()["timing_note"]
    assert [p.label for p in there.points] == [p.label for p in here.points]
    for a, b in zip(here.points, there.points):
        assert a.errors == pytest.approx(b.errors, rel=1e-12, abs=1e-15)
    assert there.orders["position"]["variational"]["fitted"] == pytest.approx(2.0, abs=0.05)  # the declared order


def test_several_sweeps_one_after_another_and_on_workers(two_workers, tmp_path):
    from rodopt.cli import main

    scene = tmp_path / "c.yaml"
    scene.write_text("rod: {length: 1.0, stiffness: [1, 1, 1]}\n"
                     "ends: {start: {position: [0, 0, 0], rotation: identity}, end: {force: [1.0, 0, 0]}}\n"
                     "discretisation: {elements: 10}\n")
    args = ["sweep", str(scene), "--param", "ends.end.force[0]", "--to", "2", "--param", "rod.stiffness[1]", "--to",
            "2", "--steps", "3", "--no-render", "--quiet"]
    assert main(args + ["--out", str(tmp_path / "here")]) == 0
    assert main(args + ["--out", str(tmp_path / "there"), "--scheduler", two_workers.scheduler.address]) == 0
    for name in ("ends.end.force-0", "rod.stiffness-1"):
        a = pd.read_csv(tmp_path / "here" / name / "branch.csv")
        b = pd.read_csv(tmp_path / "there" / name / "branch.csv")
        pd.testing.assert_frame_equal(a, b, rtol=1e-12)
        assert (tmp_path / "there" / name / "report.html").is_file()  # written there, shipped back
    index = json.loads((tmp_path / "there" / "sweeps.json").read_text())
    assert [e["param"] for e in index] == ["ends.end.force[0]", "rod.stiffness[1]"] and all(e["exit"] == 0 for e in index)
    # the tip moment of the cantilever is the load times the tip height: the physics survives the trip
    b = pd.read_csv(tmp_path / "there" / "ends.end.force-0" / "branch.csv")
    np.testing.assert_allclose(b.start_moment_y, b.force_x * b.end_position_z, rtol=1e-9)
    assert main(args[:6] + ["--param", "rod.length", "--out", str(tmp_path / "bad")]) == 2  # one --to, two --param
    assert not (tmp_path / "bad").exists()
    np.testing.assert_allclose(b.start_moment_y, b.force_x * b.end_position_z, rtol=1e-9)
    assert main(args[:6] + ["--param", "rod.length", "--out", str(tmp_path / "bad")]) == 2  # one --to, two --param
    assert not (tmp_path / "bad").exists()


def test_a_row_is_the_answer_its_error_columns_bound(tmp_path):
    """Where every check ran, the row's numbers are rodopt's answer and its error columns
    bound their distance from the elastica (Bisshopp-Drucker); where only the label ran, the
    variational solution on 16 elements, without an error bar, off by its O(h^2). A point
    read back from disk keeps its answer and status."""
    loads = [0.5, 1.0, 1.5, 2.0]
    b = rodopt.solve_many(cantilever(N=16), {"ends.end.force[0]": loads}, checks={"level": "label", "cross_check": [0, 2]},
                          out=tmp_path / "b")
    t = b.table
    assert t.answer.tolist() == ["hamiltonian", "variational", "hamiltonian", "variational"]
    assert (t.elements == 16).all()
    for i, P in enumerate(loads):
        err = abs(t.end_x[i] - bisshopp_drucker(P)["delta_over_L"])
        if t.checks[i] == "all":
            assert err <= t.error_end_position[i] + 1e-12 and t.error_end_position[i] < 1e-8
        else:
            assert np.isnan(t.error_end_position[i]) and 1e-6 < err < 2e-3  # h^2 = 4e-3
    back = b.results[2]
    assert back.status == t.status[2] == "converged" and back.answer.source == "hamiltonian"
    assert back.answer.end_position[0] == t.end_x[2] and back.why == t.message[2]


def test_an_unconfirmed_point_is_a_row_and_the_batch_exits_5(tmp_path, capsys):
    """An accuracy below any solution's rounding (1e-17): the point converged, its answer is not
    confirmed; the batch says so first and exits 5, as rodopt run does."""
    from rodopt.cli import main

    scene = tmp_path / "c.yaml"
    scene.write_text("rod: {length: 1.0, stiffness: [1, 1, 1]}\n"
                     "ends: {start: {position: [0, 0, 0], rotation: identity}, end: {force: [1.0, 0, 0]}}\n"
                     "discretisation: {elements: 12, accuracy: 1.0e-6}\n")
    code = main(["batch", str(scene), "--grid", "discretisation.accuracy=1e-6,1e-17", "--checks", "all", "--no-report",
                 "--save", "none", "--out", str(tmp_path / "b")])
    out, err = capsys.readouterr()
    assert code == 5
    assert out.splitlines()[0].endswith("1 of 2 points converged, 1 unconfirmed; cross-check: 2 agree "
                                        "(see the status and message columns)")
    assert "0 not converged, 1 unconfirmed" in err
    t = pd.read_csv(tmp_path / "b" / "results.csv")
    assert t.status.tolist() == ["converged", "unconfirmed"] and "accuracy 1e-17 is not met" in t.message[1]
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["status"] == "unconfirmed"
