"""The sdtk module as a user meets it: the thesis numbers, the CLI's results and messages,
errors, argument handling, the file readers and the docstrings."""
import math
import os

import numpy as np
import pytest

import sdtk

GAMMA_THESIS = 0.0244931067698  # ||T_zw||_2 of the seed H2 design (Octave reference)


def assert_same_structure(ours, theirs, path="", skip=("time_s",)):
    """`ours` (the module's dicts, lists, numpy arrays) equals `theirs` (parsed JSON) to 1e-12."""
    if isinstance(theirs, dict):
        assert isinstance(ours, dict), path
        assert set(ours) == set(theirs), (path, set(ours) ^ set(theirs))
        for k in theirs:
            if k not in skip:
                assert_same_structure(ours[k], theirs[k], f"{path}.{k}", skip)
    elif isinstance(theirs, list) and theirs and all(isinstance(x, dict) for x in theirs):
        assert len(ours) == len(theirs), path
        for i, (a, b) in enumerate(zip(ours, theirs)):
            assert_same_structure(a, b, f"{path}[{i}]", skip)
    elif isinstance(theirs, list) and theirs and all(isinstance(x, str) for x in theirs):
        assert list(ours) == theirs, (path, ours, theirs)
    elif isinstance(theirs, list) and not path.endswith(("poles", "eig")) and any(
            x is None or isinstance(x, list) for x in theirs):
        assert len(ours) == len(theirs), path  # missing values or nested lists: element by element
        for i, (a, b) in enumerate(zip(ours, theirs)):
            assert_same_structure(a, b, f"{path}[{i}]", skip)
    elif isinstance(theirs, list):
        if path.endswith(("poles", "eig")) and theirs:
            theirs = [complex(re, im) for re, im in theirs]
        np.testing.assert_allclose(np.asarray(ours, dtype=complex if np.iscomplexobj(ours) else float),
                                   np.asarray(theirs), rtol=1e-12, atol=1e-300, err_msg=path)
    elif isinstance(theirs, float):
        assert math.isclose(ours, theirs, rel_tol=1e-12), (path, ours, theirs)
    else:
        assert ours == theirs, (path, ours, theirs)


def test_imported_from_the_tree_ctest_points_at():
    assert os.path.dirname(sdtk.__file__).startswith(os.environ.get("PYTHONPATH", "").split(os.pathsep)[0])
    assert sdtk.__version__ == "0.1.0"


def test_dlqr_of_the_qball_x_subsystem_matches_the_cli(cli_json):
    sampled = sdtk.c2d(sdtk.qball.x_position(), 0.005)
    K, X, eig = sdtk.dlqr(sampled.A, sampled.B, np.eye(5), np.eye(1))
    j = cli_json("dlqr")  # the built-in ZOH X subsystem at 5 ms, Q = I5, R = 1
    np.testing.assert_allclose(K, np.array(j["K"]), rtol=1e-12)
    np.testing.assert_allclose(X, np.array(j["X"]), rtol=1e-12)
    assert np.all(np.abs(eig) < 1)


def test_h2_reproduces_the_thesis_gamma_and_the_lmi_route_agrees():
    d = sdtk.h2()
    assert d.gamma == pytest.approx(GAMMA_THESIS, rel=1e-9)
    assert d.gamma_riccati == pytest.approx(d.gamma, rel=1e-9)
    assert np.all(d.eig.real < 0)
    assert sdtk.h2norm(sdtk.qball.h2_seed_plant(), d.controller) == pytest.approx(d.gamma, rel=1e-12)
    lmi = sdtk.h2(method="lmi")
    assert lmi.gamma == pytest.approx(GAMMA_THESIS, rel=1e-5)


def test_discrete_h2_forms():
    predictor = sdtk.h2(Ts=0.002)
    current = sdtk.h2(Ts=0.002, form="current")
    assert predictor.controller.Ts == current.controller.Ts == 0.002
    assert np.all(predictor.controller.D == 0)
    assert current.gamma < predictor.gamma  # the current estimator uses y[k] too
    with pytest.raises(sdtk.InputError, match="form applies to discrete plants"):
        sdtk.h2(form="current")


def test_compare_is_the_cli_json(cli_json):
    ours = sdtk.compare(rates_hz=[1000, 500, 100], simulate=False)
    theirs = cli_json("compare", "--rates", "1000,500,100", "--no-simulation")
    assert_same_structure(ours, theirs)
    lqr = next(d for d in ours["designs"] if d["design"] == "lqr" and d["method"] == "zoh")
    assert isinstance(lqr["rates"][0]["poles"], np.ndarray) and np.iscomplexobj(lqr["rates"][0]["poles"])
    assert [r["design"] for r in ours["recommendations"]] == ["lqr", "h2"]


def test_compare_of_a_user_plant_is_the_cli_json(cli_json, tmp_path):
    """A DC motor (LQR on a StateSpace) and the textbook scalar generalized plant (H2), as
    `sdtk compare --plant` compares them; the prewarp method without a gain crossover is
    skipped with a note, not an abort."""
    motor = sdtk.StateSpace([[0, 1], [0, -10]], [[0], [50]])
    (tmp_path / "motor.yaml").write_text("A: [[0, 1], [0, -10]]\nB: [[0], [50]]\n")
    rates = ["--rates", "1000,100,20", "--rate", "100"]
    ours = sdtk.compare(rate_hz=100, rates_hz=[1000, 100, 20], plant=motor)
    assert_same_structure(ours, cli_json("compare", "--plant", str(tmp_path / "motor.yaml"), *rates))
    assert [d["design"] for d in ours["designs"]] == ["lqr"] * 4
    scalar = sdtk.GeneralizedPlant(A=[[-1]], B1=[[1, 0]], B2=[[1]], C1=[[1], [0]], C2=[[1]], D11=[[0, 0], [0, 0]],
                                   D12=[[0], [1]], D21=[[0, 1]], D22=[[0]])
    (tmp_path / "scalar.yaml").write_text("A: [[-1]]\nB1: [[1, 0]]\nB2: [[1]]\nC1: [[1], [0]]\nC2: [[1]]\n"
                                          "D11: [[0, 0], [0, 0]]\nD12: [[0], [1]]\nD21: [[0, 1]]\nD22: [[0]]\n")
    ours = sdtk.compare(rate_hz=100, rates_hz=[1000, 100, 20], plant=scalar, x0=[1.0])
    assert_same_structure(ours, cli_json("compare", "--plant", str(tmp_path / "scalar.yaml"), "--x0", "1", *rates))
    with pytest.raises(sdtk.InputError, match="x0 has 2 entries"):
        sdtk.compare(plant=scalar, x0=[1.0, 2.0])
    with pytest.raises(sdtk.InputError, match="does not apply to plant="):
        sdtk.compare(plant=motor, model=sdtk.qball.Parameters())


def test_identify_is_the_cli_json(cli, cli_json, tmp_path):
    log = tmp_path / "sim.csv"
    code, _, err = cli("simulate-log", "-o", str(log), "--excitation", "prbs", "--noise", "0.1", "--seed", "7")
    assert code == 0, err
    theirs = cli_json("identify", str(log), "--time", "t", "--input", "u", "--output", "y")
    ours = sdtk.identify(log, time="t", input="u", output="y")  # a pathlib.Path or a str
    assert_same_structure(ours, theirs)
    assert ours["parameters"]["delta"]["value"] == pytest.approx(15.0, rel=0.1)
    # The same log read into Python, and simulated in Python.
    read = sdtk.read_log(str(log), time="t", input="u", output="y")
    assert len(read) == len(read.t) == len(read.y) > 100
    assert_same_structure(sdtk.identify([read]), theirs, skip=("time_s", "name", "logs"))
    fit = sdtk.identify(sdtk.simulate_log(delta=20.0, noise_std=0.05, seed=3))
    assert fit["parameters"]["delta"]["value"] == pytest.approx(20.0, rel=0.1)


def test_errors_carry_the_library_message(cli, tmp_path):
    bad = tmp_path / "plant.yaml"
    bad.write_text("A: [[0, 1], [0, 0]]\nB: [[0], [1], [2]]\n")
    with pytest.raises(sdtk.InputError) as e:
        sdtk.load_plant(str(bad))
    code, _, err = cli("lqr", "--plant", str(bad))
    assert code == 2
    assert err.strip() == f"sdtk: error: {e.value}"
    assert isinstance(e.value, ValueError) and isinstance(e.value, sdtk.Error)


def test_numerical_errors_name_the_condition():
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])  # the unstable mode at +1 is not controllable
    with pytest.raises(sdtk.NumericalError) as e:
        sdtk.lqr(A, B, np.eye(2), np.eye(1))
    assert e.value.failure == "not stabilizable"
    assert "stabiliz" in str(e.value)
    assert isinstance(e.value, ArithmeticError)
    with pytest.raises(sdtk.NumericalError):
        sdtk.care(A, B, np.array([[1.0, 2.0], [0.0, 1.0]]), np.eye(1))  # Q not symmetric


def test_arguments_are_checked_not_guessed():
    A, B = np.eye(2), np.ones((2, 1))
    with pytest.raises(sdtk.InputError, match="1-D|dimension"):
        sdtk.dlqr(A, np.ones(2), np.eye(2), np.eye(1))  # row or column? refused
    with pytest.raises(sdtk.InputError, match="prewarp_rad_s applies to method 'prewarp'"):
        sdtk.c2d((A, B), 0.01, "tustin", prewarp_rad_s=10.0)
    with pytest.raises(sdtk.InputError, match="delay_s applies to method 'zoh'"):
        sdtk.c2d((A, B), 0.01, "tustin", delay_s=0.01)
    with pytest.raises(sdtk.InputError):
        sdtk.c2d((A, B), 0.01, "no-such-method")
    with pytest.raises(sdtk.InputError, match="unknown log option"):
        sdtk.read_log("x.csv", colum="t")
    # Scalars are 1 x 1 matrices; lists convert like numpy arrays.
    K, _, _ = sdtk.lqr([[0.0]], [[1.0]], 1.0, 1.0)
    assert K.shape == (1, 1) and K[0, 0] == pytest.approx(1.0)


def test_c2d_with_an_input_delay_grows_the_state():
    d = sdtk.c2d(sdtk.qball.x_position(), 0.002, delay_s=0.003)  # one and a half samples
    assert d.states == 5 + 2
    assert sdtk.c2d(sdtk.qball.x_position(), 0.002).states == 5
    assert sdtk.dc_gain(sdtk.c2d(sdtk.qball.altitude(), 0.002)) is None  # Z is a double integrator


def test_kalman_and_lqrd_results():
    plant = sdtk.qball.x_position()
    k = sdtk.kalmd(plant.A, plant.C, np.eye(5), 0.01 * np.eye(5), 0.002)
    assert np.all(np.abs(k.eig) < 1) and k.M.shape == (5, 5)
    L, P, eig = sdtk.lqe(plant.A, np.eye(5), plant.C, np.eye(5), np.eye(5))
    assert np.all(eig.real < 0)
    d = sdtk.lqrd(plant.A, plant.B, np.eye(5), np.eye(1), 0.002)
    assert np.all(np.abs(d.eig) < 1)
    # x0' X x0 is the optimal continuous cost; at 500 Hz it is within 0.01 % of the continuous
    # LQR's 0.365173 from x0 = [0.5 0 0 0 0] (README).
    x0 = np.array([0.5, 0, 0, 0, 0])
    assert x0 @ d.X @ x0 == pytest.approx(x0 @ sdtk.lqr(plant.A, plant.B, np.eye(5), np.eye(1)).X @ x0, rel=1e-3)


def test_file_readers_on_the_examples(source_dir, tmp_path):
    ex = os.path.join(source_dir, "examples")
    p = sdtk.load_model(os.path.join(ex, "qball_x4.yaml"))
    assert (p.Kf, p.delta, p.m) == (120.0, 15.0, 1.4)
    plant = sdtk.load_plant(os.path.join(ex, "plant.yaml"))
    assert plant.states == 5 and not plant.is_discrete
    g = sdtk.load_generalized_plant(os.path.join(ex, "h2_plant.yaml"))
    assert sdtk.h2(g).gamma == pytest.approx(GAMMA_THESIS, rel=1e-9)
    problem = sdtk.load_riccati_problem(os.path.join(ex, "riccati_problem.yaml"))
    assert sdtk.care(**problem).relative_residual < 1e-12
    k = sdtk.load_controller(os.path.join(ex, "controller.yaml"))  # the continuous H2 controller
    assert k.controller.Ts == 0 and k.provenance["design"] == "h2"
    assert sdtk.h2norm(g, k.controller) == pytest.approx(GAMMA_THESIS, rel=1e-9)
    log = sdtk.read_log(os.path.join(ex, "motor_log.csv"), time="t", input="u", output="y")
    assert len(log) == 301
    out = tmp_path / "k.yaml"
    sdtk.save_controller(str(out), k.controller, {"note": "round trip"})
    again = sdtk.load_controller(str(out))
    np.testing.assert_array_equal(again.controller.D, k.controller.D)
    assert again.provenance == {"note": "round trip"}


PUBLIC = ["c2d", "d2c", "lqr", "dlqr", "lqrd", "kalmd", "care", "dare", "lqe", "dlqe", "h2", "h2norm", "compare",
          "identify", "read_log", "simulate_log", "load_plant", "load_generalized_plant", "load_riccati_problem",
          "load_controller", "save_controller", "load_model", "save_model", "closed_loop", "poles", "dc_gain"]


@pytest.mark.parametrize("name", PUBLIC)
def test_every_function_is_documented(name):
    doc = getattr(sdtk, name).__doc__
    assert doc and len(doc) > 80, name


def test_docstrings_state_the_math():
    assert "A'XE + E'XA - (E'XB + S) R^-1 (B'XE + S') + Q = 0" in sdtk.care.__doc__
    assert "(R + B'XB)^-1 (B'XA + S')" in sdtk.dare.__doc__
    assert "s = (2/T)(z - 1)/(z + 1)" in sdtk.c2d.__doc__
    assert "Van Loan" in sdtk.lqrd.__doc__


def test_printing_a_result_shows_its_fields():
    # The first line of Python: print(sdtk.dlqr(A, B, Q, R)) shows the gain, not an address.
    text = repr(sdtk.dlqr([[1, 1], [0, 1]], [[0], [1]], np.eye(2), 1.0))
    assert text.startswith("RiccatiSolution(") and "K=[[0.42208244 1.24392885]]" in text
    assert "relative_residual=" in text and " at 0x" not in text
    assert "gamma=" in repr(sdtk.h2()) and "controller=StateSpace(" in repr(sdtk.h2())
