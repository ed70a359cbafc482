"""The module refuses what it would otherwise ignore, as the command line does (issue 13 item 3):
an argument that does not apply raises sdtk.InputError with a message naming it."""
import numpy as np
import pytest

import sdtk


def test_h2_refuses_a_model_beside_a_plant():
    with pytest.raises(sdtk.InputError, match="model .* does not apply to plant="):
        sdtk.h2(sdtk.qball.h2_seed_plant(), model=sdtk.qball.Parameters())
    # The model alone sets the seed plant it designs for.
    p = sdtk.qball.Parameters()
    p.Kf = 100.0
    assert sdtk.h2(model=p).gamma != pytest.approx(sdtk.h2().gamma, rel=1e-6)


@pytest.mark.parametrize("argument", [{"duration_s": 3.0}, {"seed": 3}])
def test_compare_without_simulation_refuses_its_settings(argument):
    with pytest.raises(sdtk.InputError, match=list(argument)[0]):
        sdtk.compare(rates_hz=[500], simulate=False, **argument)


def test_identify_refuses_a_search_bound_beside_a_fixed_delay():
    log = sdtk.simulate_log(seed=2)
    with pytest.raises(sdtk.InputError, match="max_delay_s"):
        sdtk.identify(log, delay_s=0.01, max_delay_s=0.05)
    # The bound of the search applies: the estimate stays inside it.
    free = sdtk.identify(sdtk.simulate_log(delay_s=0.03, seed=2))
    bounded = sdtk.identify(sdtk.simulate_log(delay_s=0.03, seed=2), max_delay_s=0.02)
    assert free["logs"][0]["parameters"]["delay"]["value"] == pytest.approx(0.03, abs=1e-9)
    assert bounded["logs"][0]["parameters"]["delay"]["value"] <= 0.02 + 1e-12


def test_c2d_and_d2c_refuse_what_they_would_ignore():
    P = sdtk.qball.x_position()
    with pytest.raises(sdtk.InputError, match="Nyquist"):
        sdtk.c2d(P, 0.01, "prewarp", prewarp_rad_s=1e6)
    with pytest.raises(sdtk.InputError, match="prewarp_rad_s applies to method 'prewarp'"):
        sdtk.d2c(sdtk.c2d(P, 0.01), "tustin", prewarp_rad_s=10.0)
    with pytest.raises(sdtk.InputError, match="Ts"):
        sdtk.c2d(P, 0.0)
    with pytest.raises(sdtk.InputError, match="form"):
        sdtk.h2(form="predictor")  # the seed plant is continuous


def test_compare_refuses_a_model_beside_a_plant_and_x0_without_one():
    motor = sdtk.StateSpace([[-15.0]], [[15.0]])
    with pytest.raises(sdtk.InputError, match="model"):
        sdtk.compare(plant=motor, model=sdtk.qball.Parameters(), simulate=False)
    with pytest.raises(sdtk.InputError, match="x0"):
        sdtk.compare(x0=np.array([1.0, 0, 0, 0, 0]), simulate=False)
