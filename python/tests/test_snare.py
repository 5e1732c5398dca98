"""The Python package against the engine: each test can fail on a wrong conversion, a lost
field or a swallowed error. Run by `cargo test --release --test python` (tests/python.rs), which
builds the package into a virtual environment first."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import snare

ROOT = Path(__file__).resolve().parents[2]
PENDULUM = ROOT / "scenes" / "pendulum.ron"
THROW = ROOT / "scenes" / "throw.ron"
SHORT = {"solver.duration": 0.05}


def test_a_path_a_ron_string_and_a_dict_give_the_same_run():
    by_path = snare.run(PENDULUM, set=SHORT)
    by_text = snare.run(PENDULUM.read_text().replace("duration: 1.0", "duration: 0.05"))
    as_dict = json.loads(json.dumps(by_path.summary))  # any JSON-able form
    assert by_path.summary["status"] == "complete" == by_text.summary["status"]
    for name, column in by_path.series.items():
        assert np.array_equal(column, by_text.series[name]), name
    # The dict form: the resolved scene the CLI writes, read back through JSON.
    scene = snare_scene_dict(PENDULUM, 0.05)
    by_dict = snare.run(scene)
    by_json = snare.run(json.dumps(scene), set={"solver.output_every": 500})
    assert np.array_equal(by_dict.series["time"], by_path.series["time"])
    assert np.array_equal(by_json.series["total_energy"], by_dict.series["total_energy"])
    assert np.array_equal(by_dict.series["kinetic_energy"], by_path.series["kinetic_energy"])
    assert as_dict["steps"] == by_path.summary["steps"]


def snare_scene_dict(path, duration):
    """The pendulum scene as the JSON form's dict (the schema's JSON: enum variants as keys)."""
    return {
        "name": "cable_pendulum",
        "thread": {
            "section": {"circular": {"young": 1e7, "diameter": 0.005, "density": 1000.0}},
            "axial": "full",
            "bending": "exact",
        },
        "threads": [{"start": [0.0, 0.0, 0.0], "end": [1.2, 0.0, 0.0], "elements": 8}],
        "supports": [{"at": {"thread": 0, "node": 0}, "kind": "pinned"}],
        "gravity": {"uniform": {"g": [0.0, 0.0, -9.81]}},
        "solver": {"dynamic": {"integrator": "velocity_verlet", "dt": 2e-5, "duration": duration, "output_every": 500}},
    }


def test_the_series_are_float_arrays_with_their_units():
    run = snare.run(PENDULUM, set=SHORT)
    t = run.series["time"]
    assert t.dtype == np.float64 and t.ndim == 1
    assert t[0] == 0.0 and math.isclose(t[-1], 0.05, rel_tol=1e-12)
    assert run.units["time"] == "time [s]"
    # 0.05 s at 2e-5 s, a row every 500 steps: 6 rows.
    assert len(t) == 6 and all(len(c) == 6 for c in run.series.values())
    # The energy the series carries closes: kinetic + potential equals the total column.
    s = run.series
    assert np.allclose(s["kinetic_energy"] + s["potential_energy"], s["total_energy"], rtol=1e-12, atol=1e-12)


def test_the_dataframe_has_the_series_columns():
    pandas = pytest.importorskip("pandas")
    run = snare.run(PENDULUM, set=SHORT)
    frame = run.frame
    assert isinstance(frame, pandas.DataFrame) and list(frame.columns) == list(run.series)


def test_a_run_in_pieces_is_the_run_whole_to_the_bit():
    whole = snare.Simulation(PENDULUM, set=SHORT)
    whole.run()
    pieces = snare.Simulation(PENDULUM, set=SHORT)
    pieces.run_until(0.02)
    assert math.isclose(pieces.time, 0.02, abs_tol=2e-5)
    pieces.step(100)
    pieces.run()
    assert pieces.summary["status"] == "complete"
    for name, column in whole.series.items():
        assert np.array_equal(column, pieces.series[name]), name
    a, b = whole.threads()[0], pieces.threads()[0]
    assert np.array_equal(a.points, b.points) and np.array_equal(a.tension, b.tension)


def test_the_state_is_read_as_arrays_of_the_scene():
    sim = snare.Simulation(PENDULUM, set=SHORT)
    (thread,) = sim.threads()
    # 8 elements: 9 nodes, pinned at the origin, straight along x before the run.
    assert thread.points.shape == (9, 3) and thread.tension.shape == (8,)
    assert np.allclose(thread.points[:, 0], np.linspace(0.0, 1.2, 9)) and np.all(thread.points[:, 1:] == 0.0)
    sim.run()
    (thread,) = sim.threads()
    assert np.array_equal(thread.points[0], [0.0, 0.0, 0.0])
    assert thread.points[-1, 2] < -0.01  # the free end fell
    assert np.all(thread.tension > 0.0)  # a hanging thread pulls on its pin
    assert sim.spheres().position.shape == (0, 3) and sim.bullets().position.shape == (0, 3)


def test_spheres_and_the_net_are_read_back():
    sim = snare.Simulation(ROOT / "scenes" / "paper_capture.ron", set={"solver.duration": 0.002})
    sim.run()
    spheres, bullets = sim.spheres(), sim.bullets()
    assert spheres.position.shape == (196, 3) and spheres.velocity.shape == (196, 3)
    assert spheres.id.dtype == np.uint64 and np.array_equal(spheres.id, np.arange(1, 197))
    assert np.all(spheres.radius == 0.15)
    assert bullets.position.shape == (4, 3)
    # 21 m/s at 30° from the travel: each bullet's speed.
    assert np.allclose(np.linalg.norm(bullets.velocity, axis=1), 21.0, rtol=0.05)
    assert len(sim.threads()) == 18 and sim.captured().shape == (196,) and not sim.captured().any()


def test_the_bodies_are_read_back():
    sim = snare.Simulation(ROOT / "scenes" / "net_cylinder.ron", set={"solver.duration": 0.001})
    sim.run()
    b = sim.bodies()
    assert b.center.shape == (1, 3) and b.orientation.shape == (1, 4)
    # The cylinder lies at rest where the scene puts it, its axis (the shape's y) along x.
    assert np.allclose(b.center[0], [0.0, 0.0, 4.0]) and np.allclose(b.origin[0], b.center[0])
    x, y, z, w = b.orientation[0]
    axis = [2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)]  # R·ŷ
    assert np.allclose(np.abs(axis), [1.0, 0.0, 0.0], atol=1e-12)
    assert np.all(b.velocity == 0.0) and np.all(b.angular_velocity == 0.0)
    assert snare.Simulation(PENDULUM).bodies().center.shape == (0, 3)


def test_the_tether_is_read_back():
    sim = snare.Simulation(ROOT / "scenes" / "paper_capture_tether.ron", set={"solver.duration": 0.2})
    assert sim.tether().paid_out == 0.5 and sim.tether().tension == 0.0
    sim.run()
    t = sim.tether()
    # The chaser is held 0.5 m behind the fold; the net has pulled line off the 50 N brake.
    assert np.array_equal(t.position, [0.0, 0.0, -0.5]) and np.all(t.velocity == 0.0)
    assert t.paid_out > 1.0 and math.isclose(t.tension, 50.0, rel_tol=1e-9)
    assert math.isclose(t.length, float(np.linalg.norm(t.knot - t.position)), rel_tol=1e-12)
    assert math.isclose(t.tension, sim.series["tether_tension"][-1], rel_tol=1e-9)
    assert snare.Simulation(PENDULUM).tether() is None


def test_an_invalid_field_is_a_scene_error_naming_its_path():
    with pytest.raises(snare.SceneError) as e:
        snare.Simulation(PENDULUM, set={"solver.dt": -1.0})
    paths = [p for p, _ in e.value.fields]
    assert "solver.dt" in paths, e.value.fields
    assert "solver.dt" in str(e.value)
    # A dict with two bad fields names both.
    scene = snare_scene_dict(PENDULUM, 0.05)
    scene["threads"][0]["elements"] = 0
    scene["solver"]["dynamic"]["dt"] = -1.0
    with pytest.raises(snare.SceneError) as e:
        snare.Simulation(scene)
    paths = [p for p, _ in e.value.fields]
    assert any("elements" in p for p in paths) and "solver.dt" in paths, paths


def test_a_syntax_error_has_its_line_and_column():
    text = PENDULUM.read_text().replace("elements: 8", "elements: 8,,")
    with pytest.raises(snare.SceneError) as e:
        snare.Simulation(text)
    assert e.value.line == 11 and e.value.column > 0 and e.value.fields == []


def test_an_unknown_path_is_a_scene_error_and_a_missing_file_an_os_error():
    with pytest.raises(snare.SceneError, match="no_such_field"):
        snare.Simulation(PENDULUM, set={"solver.no_such_field": 1})
    with pytest.raises(OSError, match="cannot read"):
        snare.Simulation(ROOT / "scenes" / "no_such_scene.ron")


def test_a_run_that_blows_up_is_a_run_error_with_the_part_that_ran():
    # Explicit far above the critical step, forced: the guard stops it.
    with pytest.raises(snare.RunError) as e:
        snare.run(PENDULUM, set={"solver.dt": 2e-3, "solver.force_step": True, "solver.duration": 0.5})
    assert e.value.summary["status"] == "failed" and e.value.summary["failure"]
    assert e.value.summary["steps"] < 250


def test_a_finished_run_cannot_run_again():
    sim = snare.Simulation(PENDULUM, set=SHORT)
    sim.run()
    with pytest.raises(snare.UsageError):
        sim.run()
    with pytest.raises(snare.UsageError):
        snare.Simulation(3.0)
