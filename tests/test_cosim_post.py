"""A co-simulation run's post-processing (one generated loop over the packed states) against the Functions it fuses.

The fused columns (assembled states, accelerations, energies) are checked
column by column against the subsystems' own Functions in CasADi's VM; the
initial exchange against the plain fixed-point iteration of ``kin`` and
``wrench``; and a non-finite state in the columns the loop did not check is
still caught.
"""

import numpy as np
import pytest

from equipoise.cases import get_case
from equipoise.coupling import CouplingDivergedError, Partition, cosimulate, initial_exchange
from equipoise.coupling.checks import check_run, columns
from equipoise.coupling.labels import parse_scheme
from equipoise.coupling.master import run_packed
from equipoise.dynamics.records import KIN_SIZE
from equipoise.system.monolithic import SystemFunctions


@pytest.fixture(scope="module")
def thesis():
    c = get_case("two-link-smd", "intermediate")
    return c.system, c.x0, Partition(c.system), SystemFunctions(c.system)


def _packed(part, scheme, x0, N, dt=1e-3):
    tau = np.zeros(part.m)
    z = scheme.initial_state(part, x0, *initial_exchange(part, x0, tau))
    n_b = min(scheme.degree, N)
    from equipoise.coupling.master import _loop

    Tau = np.tile(tau, 3)
    return run_packed(part, scheme, z, N, dt, block=scheme.startup_block(part, n_b) if n_b else None,
                      tau_block=np.tile(Tau, n_b), run=_loop(part, scheme, None), tau_run=Tau, where="test")


@pytest.mark.parametrize("label", ["zoh-gauss-seidel", "implicit2-c1"])
def test_fused_columns_match_the_subsystems_functions(thesis, label):
    system, x0, part, fns = thesis
    scheme = parse_scheme(label)
    ZD, unchecked = _packed(part, scheme, x0, 40)
    assert ZD.flags.f_contiguous and unchecked == scheme.degree + 1
    X, A, T, V = columns(part, scheme, fns, ZD, np.zeros(part.m))
    zp, W, K = scheme.unpack(part, ZD[:-2])
    np.testing.assert_array_equal(X, part.assembled_states(zp))
    m = part.m
    for j in (0, 1, 17, 40):
        a_p = np.asarray(part.primary.ode(zp[part.xp_slice, j], np.zeros(m), W[:, j]), float).ravel()[m:]
        np.testing.assert_allclose(A[:m, j], a_p, rtol=1e-13, atol=1e-13)
        for i, (e, it) in enumerate(zip(system.equipment, part.items)):
            s = part.item_slices[i][0]
            xd = np.asarray(it.ode(zp[s, j], K[KIN_SIZE * i:KIN_SIZE * (i + 1), j]), float).ravel()
            np.testing.assert_allclose(A[system.equipment_slice(e.name), j], xd[e.nq:2 * e.nq], rtol=1e-13,
                                       atol=1e-13)
        Tj, Vj, _ = (float(v) for v in fns.energy(X[:, j]))
        assert T[0, j] == pytest.approx(Tj, rel=1e-13, abs=1e-15) and V[0, j] == pytest.approx(Vj, rel=1e-13, abs=1e-15)


def test_initial_exchange_is_the_fixed_point_of_kin_and_wrench(thesis):
    system, x0, part, _ = thesis
    W, K = initial_exchange(part, x0, np.zeros(part.m))
    x_p, x_e = part.split(part.plant_state(x0))
    K_vm = np.asarray(part.primary.kin(x_p, np.zeros(part.m), W), float).ravel()
    W_vm = np.concatenate([np.asarray(it.wrench(x, K_vm[KIN_SIZE * i:KIN_SIZE * (i + 1)]), float).ravel()
                           for i, (it, x) in enumerate(zip(part.items, x_e))])
    np.testing.assert_allclose(K, K_vm, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(W, W_vm, rtol=1e-12, atol=1e-12)


def test_a_non_finite_state_in_the_unchecked_columns_is_caught(thesis):
    system, x0, part, fns = thesis
    scheme = parse_scheme("implicit2-c1")
    ZD, unchecked = _packed(part, scheme, x0, 20)
    ZD[0, unchecked - 1] = np.nan  # inside the startup block: the loop never saw it
    t = 1e-3 * np.arange(ZD.shape[1])
    with pytest.raises(CouplingDivergedError, match="non-finite"):
        check_run(part, scheme, fns, t, ZD, np.zeros(part.m), 1e-3, unchecked=unchecked)


def test_a_whole_call_equals_its_parts(thesis):
    """cosimulate's trajectory is the packed run's assembled states, whatever the post-processing path."""
    system, x0, part, fns = thesis
    scheme = parse_scheme("zoh-gauss-seidel")
    res = cosimulate(system, x0, t_end=0.04, dt=1e-3, scheme=scheme, partition=part, functions=fns)
    ZD, _ = _packed(part, scheme, x0, 40)
    X = part.assembled_states(scheme.unpack(part, ZD[:-2])[0])
    np.testing.assert_array_equal(res.trajectory["theta1"], X[0])
    np.testing.assert_array_equal(res.trajectory["smd.r"], X[system.equipment_slice("smd").start])
