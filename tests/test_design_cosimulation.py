"""Forward sensitivities of co-simulated runs: the discrete map's exact derivative.

Checked against central differences of the same co-simulation re-run at
p ± h (h = 1e-4 p: truncation ~h² and round-off ~1e-13/h stay below 1e-7
relative), and against the monolithic run's CVODES sensitivities, which
the accurate implicit scheme must approach to its coupling error.
"""

import numpy as np
import pytest

from equipoise.cases import get_case
from equipoise.coupling.variants import CosimVariants
from equipoise.design.cosimulation import cosimulation_sensitivities
from equipoise.design.simulation import simulation_sensitivities
from equipoise.errors import InputError

NAMES = ["smd.k", "smd.c", "smd.mass"]
P0 = np.array([1000.0, 30.0, 0.2])


@pytest.mark.parametrize("scheme", ["zoh-gauss-seidel", "implicit3-c1"])
def test_sensitivities_match_central_differences_of_co_simulations(scheme):
    case = get_case("two-link-smd", "horizontal")
    s = cosimulation_sensitivities(case.system, case.x0, NAMES, t_end=0.4, dt=1e-3, scheme=scheme)
    runner = CosimVariants.of(case.system, NAMES, scheme=scheme)
    assert np.array_equal(s.x, runner.run(case.x0, P0, t_end=0.4, dt=1e-3))
    for i, name in enumerate(NAMES):
        h = 1e-4 * P0[i]
        up, down = P0.copy(), P0.copy()
        up[i] += h
        down[i] -= h
        fd = (runner.run(case.x0, up, t_end=0.4, dt=1e-3) - runner.run(case.x0, down, t_end=0.4, dt=1e-3)) / (2 * h)
        assert np.max(np.abs(s.dx[name] - fd)) <= 1e-6 * np.max(np.abs(fd)), name
        assert np.all(s.dx[name][:, 0] == 0)  # the initial state is held


def test_the_implicit_scheme_approaches_the_monolithic_sensitivities():
    case = get_case("two-link-smd", "horizontal")
    co = cosimulation_sensitivities(case.system, case.x0, NAMES, t_end=0.4, dt=1e-3, scheme="implicit3-c1")
    mono = simulation_sensitivities(case.system, case.x0, NAMES, t_end=0.4, dt=1e-3)
    for name in NAMES:
        gap = np.max(np.abs(co.dx[name] - mono.dx[name])) / np.max(np.abs(mono.dx[name]))
        assert gap < 1e-5, (name, gap)  # measured 2e-8 to 1.5e-6; zoh-gauss-seidel is off by 0.5-1 %


def test_a_parameter_the_co_simulation_does_not_carry_is_an_input_error():
    case = get_case("two-link-smd", "horizontal")
    with pytest.raises(InputError, match="not carried by the co-simulation"):
        cosimulation_sensitivities(case.system, case.x0, ["smd.site_x"], t_end=0.1, dt=1e-3)
    with pytest.raises(InputError, match="no design parameter 'mas'"):
        cosimulation_sensitivities(case.system, case.x0, ["smd.mas"], t_end=0.1, dt=1e-3)
