"""solve, solve_many and Result against the command line on the same inputs."""

import json
import threading
import time

import numpy as np
import pytest

import motus
from conftest import CASE1, CASE2, REACH, REPO, TOLERANCE, assert_same_solution


def test_case1_equals_the_command_line(cli_solve):
    expected, _ = cli_solve(CASE1)
    r = motus.solve(CASE1)
    assert r.success and r.status == "solved"
    assert_same_solution(r, expected)
    assert r.task == expected["task"] == str(CASE1)
    assert r.final_time == pytest.approx(0.391855, rel=5e-3)
    assert r.objective_terms == expected["objective_terms"]
    assert r.sizes["variables"] == expected["variables"]
    assert r.ground_reaction_forces is None


@pytest.mark.parametrize(
    "method, flags",
    [
        ({"formulation": "dc", "discretization": "hermite", "intervals": 20},
         ["--formulation", "dc", "--discretization", "hermite", "--intervals", "20"]),
        ({"formulation": "sve", "intervals": 15}, ["--formulation", "sve", "--intervals", "15"]),
        ({"discretization": "chebyshev", "intervals": 12, "solver": "pounce"},
         ["--discretization", "chebyshev", "--intervals", "12", "--solver", "pounce"]),
    ],
)
def test_keyword_settings_equal_the_command_lines_flags(cli_solve, method, flags):
    expected, _ = cli_solve(CASE2, *flags)
    assert_same_solution(motus.solve(CASE2, **method), expected)
    assert_same_solution(motus.solve(motus.Task(CASE2, **method)), expected)


def test_a_continuation_has_the_command_lines_stages(cli_solve):
    expected, _ = cli_solve(CASE1, "--intervals", "200")
    r = motus.solve(CASE1, intervals=200)
    assert [s["intervals"] for s in r.stages] == [50, 200]
    assert r.solve_seconds == pytest.approx(sum(s["solve_seconds"] for s in r.stages), rel=1e-9)
    assert_same_solution(r, expected)


def test_the_30_dof_reach_equals_the_command_line(cli_solve):
    expected, _ = cli_solve(REACH)
    r = motus.solve(REACH)
    assert_same_solution(r, expected)
    assert r.q.shape == (len(expected["trajectory"]["time"]), 30)


def test_a_warm_start_equals_the_command_lines(cli_solve, tmp_path):
    first = motus.solve(CASE1, intervals=20)
    first.save(tmp_path / "first")
    expected, _ = cli_solve(CASE1, "--formulation", "dc", "--guess", tmp_path / "first")
    assert_same_solution(motus.solve(CASE1, formulation="dc", guess=first), expected)
    assert_same_solution(motus.solve(CASE1, formulation="dc", guess=tmp_path / "first"), expected)


def test_a_solve_that_does_not_succeed_returns_its_status(cli_solve):
    expected, _ = cli_solve(CASE2, "--max-iterations", "3", exit=1)
    r = motus.solve(CASE2, max_iterations=3)
    assert not r.success and r.status == expected["status"] != "solved"
    assert_same_solution(r, expected)


def without_timings(d):
    d = dict(d)
    d.pop("solve_seconds")
    d["stages"] = [{k: v for k, v in s.items() if k != "solve_seconds"} for s in d.get("stages", [])]
    return d


def test_save_and_load_are_the_command_lines_result_directories(cli_solve, tmp_path):
    expected, cli_dir = cli_solve(CASE1)
    r = motus.solve(CASE1)
    written = r.save(tmp_path / "py")
    assert sorted(p.name for p in map(__import__("pathlib").Path, written)) == ["result.json", "trajectory.csv"]
    saved = json.loads((tmp_path / "py" / "result.json").read_text())
    assert without_timings(saved) == without_timings(expected)
    # The file carries its trajectory.csv's checksum, which only writing computes.
    assert "trajectory_csv_checksum" in saved
    assert {k: v for k, v in saved.items() if k != "trajectory_csv_checksum"} == r.to_dict()
    # The trajectory table is byte-identical.
    assert (tmp_path / "py" / "trajectory.csv").read_bytes() == (cli_dir / "trajectory.csv").read_bytes()
    loaded = motus.load_result(cli_dir)
    assert loaded.to_dict() == expected
    assert motus.Result.load(cli_dir / "result.json").to_dict() == expected
    assert loaded.model.joint_names == r.model.joint_names


def test_exports_plots_and_animations_are_the_command_lines(cli, cli_solve, tmp_path):
    _, cli_dir = cli_solve(CASE1)
    r = motus.load_result(cli_dir)
    for fmt in ["bvh", "mot", "csv"]:
        cli("export", cli_dir, "--format", fmt, "--output", tmp_path / f"cli.{fmt}", check_exit=0)
        assert r.export(tmp_path / f"py.{fmt}") == tmp_path / f"py.{fmt}"
        assert (tmp_path / f"py.{fmt}").read_bytes() == (tmp_path / f"cli.{fmt}").read_bytes(), fmt
    r.export(tmp_path / "motion.txt", "bvh", fps=30)
    cli("export", cli_dir, "--format", "bvh", "--fps", "30", "--output", tmp_path / "cli30.bvh", check_exit=0)
    assert (tmp_path / "motion.txt").read_bytes() == (tmp_path / "cli30.bvh").read_bytes()
    assert (tmp_path / "motion.txt").read_bytes() != (tmp_path / "py.bvh").read_bytes()
    with pytest.raises(ValueError, match="fps: must be positive"):
        r.export(tmp_path / "m.bvh", fps=0)
    with pytest.raises(ValueError, match="format: `gif` is not one of bvh, mot, csv"):
        r.export(tmp_path / "m.gif")
    files = r.plot(tmp_path / "figures")
    assert files and all(f.exists() for f in files)
    page = r.animate(tmp_path / "animation.html")
    cli("animate", cli_dir, "--output", tmp_path / "cli.html", check_exit=0)
    assert page.read_bytes() == (tmp_path / "cli.html").read_bytes()


def test_solve_many_equals_the_serial_solves():
    tasks = [motus.Task(CASE1, intervals=n) for n in (20, 30)] + [
        motus.Task(CASE2, formulation=f, intervals=20) for f in ("dc", "di")
    ]
    serial = [motus.solve(t) for t in tasks]
    parallel = motus.solve_many(tasks, threads=2)
    assert len(parallel) == len(tasks)
    for a, b in zip(parallel, serial):
        assert without_timings(a.to_dict()) == without_timings(b.to_dict())
    # Paths, dicts and shared settings as for solve.
    again = motus.solve_many([CASE1, motus.Task(CASE1).to_dict()], intervals=20)
    assert again[0].objective == again[1].objective == serial[0].objective
    with pytest.raises(ValueError, match="threads: must be at least 1"):
        motus.solve_many(tasks, threads=0)


def test_solve_many_raises_the_first_bad_task(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(CASE1.read_text().replace("intervals = 50", "intervals = 1"))
    with pytest.raises(motus.TaskError, match="bad.toml: `method.intervals`"):
        motus.solve_many([CASE1, bad])


def test_progress_sees_every_iteration_and_its_exception_stops_the_solve():
    seen = []
    r = motus.solve(CASE1, progress=seen.append)
    assert [s["iteration"] for s in seen] == list(range(r.iterations + 1))
    assert seen[-1]["objective"] == pytest.approx(r.objective, rel=1e-9)

    class Enough(Exception):
        pass

    def stop_at_three(it):
        if it["iteration"] == 3:
            raise Enough("three is enough")

    with pytest.raises(Enough, match="three is enough"):
        motus.solve(CASE2, progress=stop_at_three)
    with pytest.raises(TypeError, match="progress: expected a callable"):
        motus.solve(CASE1, progress=3)


def test_the_gil_is_released_during_a_solve():
    # About a second of solving (case 2, central differences, N = 200).
    done = []
    worker = threading.Thread(target=lambda: done.append(motus.solve(CASE2, intervals=200)))
    ticks = 0
    worker.start()
    start = time.perf_counter()
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    elapsed = time.perf_counter() - start
    worker.join()
    assert done and done[0].success
    # Holding the GIL, the solve would leave this thread no turn until it ended.
    assert elapsed > 0.05 and ticks > 10, (elapsed, ticks)


def test_solve_errors_raise_solve_error_with_the_command_lines_message(cli, tmp_path):
    from conftest import BAD_INPUTS, cli_error

    path = BAD_INPUTS / "task-solver-ipm-without-hessian.toml"
    expected = cli_error(cli("solve", path, "--quiet", "--output", tmp_path / "o", check_exit=2))
    with pytest.raises(motus.SolveError) as e:
        motus.solve(path)
    assert str(e.value) == expected


def test_ground_reaction_forces_hold_the_body_up(cli_solve):
    # The Rust contact tests' task: a block on a floating base swings its arm.
    path = REPO / "crates" / "motus-ocp" / "tests" / "data" / "block_swing.toml"
    expected, _ = cli_solve(path)
    r = motus.solve(path)
    assert r.success
    assert r.contact_points == ["front_right", "front_left", "back_right", "back_left"]
    forces = r.ground_reaction_forces
    assert forces.shape == (len(r.time), 4, 3)
    np.testing.assert_allclose(
        forces.reshape(len(r.time), 12), np.array(expected["trajectory"]["forces"]), rtol=0, atol=1e-12
    )
    # Rest to rest, the mean vertical force over the motion is the weight.
    weight = 25.0 * 9.81
    up = forces[:, :, 2].sum(axis=1)
    mean = float(np.sum(0.5 * (up[1:] + up[:-1]) * np.diff(r.time))) / r.final_time
    assert abs(mean - weight) < 1e-2 * weight
    # The balance quantities are the command line's.
    assert r.contact_names == ["block"]
    np.testing.assert_allclose(r.contact_forces[:, 0, :], forces.sum(axis=1), rtol=0, atol=1e-12)
    tr = expected["trajectory"]
    for name in ("center_of_pressure", "center_of_mass", "center_of_mass_velocity"):
        want = np.array(tr[name], dtype=float)
        np.testing.assert_allclose(getattr(r, name), want, rtol=0, atol=1e-12, err_msg=name)
    np.testing.assert_array_equal(r.contact_centers_of_pressure[:, 0, :], r.center_of_pressure)
    assert r.l5_s1_moment is None and r.l5_s1_joints == []
