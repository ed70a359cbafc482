"""The cascade's flight file from Python: examples/flight/ reads as `sdtk run` reads it, a flight
composed in Python round-trips through save_flight, and what the runtime refuses is refused."""
import os

import numpy as np
import pytest

import sdtk

LOOPS = ["pitch", "roll", "yaw", "x", "y", "altitude"]
INPUTS = {"pitch": 3, "roll": 3, "yaw": 2, "x": 1, "y": 1, "altitude": 1}


@pytest.fixture()
def example(source_dir):
    return sdtk.load_flight(os.path.join(source_dir, "examples", "flight", "flight.yaml"))


def test_the_example_flight_has_every_loop_at_its_node_rate(example):
    assert (example.inner_rate_hz, example.outer_rate_hz) == (500, 100)
    assert list(example.loops) == LOOPS
    assert example.loop_files == {name: name + ".yaml" for name in LOOPS}
    for name, loop in example.loops.items():
        k = loop.controller
        rate = example.inner_rate_hz if name in ("pitch", "roll", "yaw") else example.outer_rate_hz
        assert k.Ts == pytest.approx(1 / rate, rel=1e-15), name
        assert k.B.shape[1] == INPUTS[name] and k.C.shape[0] == 1, name
    assert example.tilt_limit_rad == pytest.approx(0.35)
    assert example.fallback.watchdog_s == pytest.approx(0.3) and example.fallback.leveller_s == pytest.approx(0.02)
    assert example.attitude_compensation.model.A.shape == (8, 8) and example.attitude_compensation.L.size == 0
    assert example.position_compensation.L.shape == (13, 3)


def test_the_composed_controllers_are_the_loops_block_diagonal(example):
    att, pos = example.attitude_controller(), example.position_controller()
    assert att.D.shape == (3, 8) and pos.D.shape == (3, 3)
    assert att.Ts == pytest.approx(0.002) and pos.Ts == pytest.approx(0.01)
    # The yaw loop's gain is the last row's block on [psi, psi'] (inputs 6 and 7); zero elsewhere.
    yaw = example.loops["yaw"].controller
    assert np.array_equal(att.D[2, 6:], yaw.D[0]) and not att.D[2, :6].any()
    x = example.loops["x"].controller
    assert np.array_equal(pos.D[0, :1], x.D[0]) and not pos.D[0, 1:].any()


def test_a_flight_composed_in_python_round_trips_and_runs_through_the_cli(example, tmp_path, cli):
    example.fallback.hold_s = 0.2
    example.loop_files = {name: "my_" + name + ".yaml" for name in LOOPS}
    path = str(tmp_path / "mine.yaml")
    sdtk.save_flight(path, example)
    assert sorted(os.listdir(tmp_path)) == sorted(["mine.yaml"] + ["my_" + n + ".yaml" for n in LOOPS])
    back = sdtk.load_flight(path)
    assert back.fallback.hold_s == 0.2
    for name in LOOPS:
        for key in "ABCD":
            assert np.array_equal(getattr(back.loops[name].controller, key),
                                  getattr(example.loops[name].controller, key)), (name, key)
    # The runtime reads what Python wrote: a short lockstep flight of the saved cascade.
    code, _, err = cli("run", "demo", "--lockstep", "--duration", "0.2", "--flight", path,
                       "--out-dir", str(tmp_path / "flight"))
    assert code == 0, err


def test_what_the_runtime_refuses_python_refuses(example, tmp_path, source_dir):
    example.fallback.leveller_s = example.fallback.watchdog_s  # the leveller must come first
    with pytest.raises(sdtk.InputError, match="leveller_s"):
        example.validate()
    with pytest.raises(sdtk.InputError, match="leveller_s"):
        sdtk.save_flight(str(tmp_path / "bad.yaml"), example)
    assert os.listdir(tmp_path) == []  # nothing written on failure
    with pytest.raises(sdtk.InputError, match="altitude"):
        example.loops = {name: example.loops[name] for name in LOOPS[:5]}
    with pytest.raises(sdtk.InputError, match="pitch, roll, yaw, x, y or altitude"):
        example.loop_files = {"pich": "p.yaml"}
    text = open(os.path.join(source_dir, "examples", "flight", "flight.yaml")).read()
    (tmp_path / "typo.yaml").write_text(text.replace("inner_rate_hz:", "inner_rate:"))
    for name in LOOPS:
        (tmp_path / (name + ".yaml")).write_text(open(os.path.join(source_dir, "examples", "flight",
                                                                    name + ".yaml")).read())
    with pytest.raises(sdtk.InputError, match=r"typo.yaml.*inner_rate"):
        sdtk.load_flight(str(tmp_path / "typo.yaml"))
