"""Forward sensitivities of a monolithic simulation (CVODES) against central differences of reference runs."""

import numpy as np
import pytest

from equipoise.cases import get_case
from equipoise.design.simulation import simulation_sensitivities
from equipoise.errors import InputError
from equipoise.simulation.run import simulate
from test_design_sensitivity import _moved

NAMES = ["smd.mass", "smd.k", "smd.c", "smd.site_x"]


@pytest.fixture(scope="module")
def run():
    case = get_case("two-link-smd", "horizontal")
    return case, simulation_sensitivities(case.system, case.x0, NAMES, t_end=0.5, dt=0.01)


def test_the_states_are_the_reference_simulation(run):
    case, s = run
    ref = simulate(case.system, case.x0, t_end=0.5, dt=0.01, method="reference")
    assert np.max(np.abs(s.x - np.vstack([ref[c] for c in s.state_names]))) < 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_forward_sensitivities_match_central_differences_of_reference_runs(run, name):
    case, s = run
    value = s.params[NAMES.index(name)].nominal
    h = 1e-3 * max(1.0, abs(value))  # the runs agree to ~1e-11: a smaller step drowns d/dc in their noise
    X = []
    for sgn in (1, -1):
        tr = simulate(_moved(case.system, name, value + sgn * h), case.x0, t_end=0.5, dt=0.01, method="reference")
        X.append(np.vstack([tr[c] for c in s.state_names]))
    fd = (X[0] - X[1]) / (2 * h)
    assert np.max(np.abs(s.dx[name] - fd)) <= 1e-5 * np.max(np.abs(fd))
    assert np.all(s.dx[name][:, 0] == 0)  # the initial state is held


def test_an_unknown_parameter_is_an_input_error():
    case = get_case("two-link-smd", "horizontal")
    with pytest.raises(InputError, match="no design parameter 'mas'"):
        simulation_sensitivities(case.system, case.x0, ["smd.mas"], t_end=0.1, dt=0.01)
