"""Comparison helpers against numbers computed here by hand, and fitted orders on known slopes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from equipoise.results import Trajectory
from equipoise.results.compare import (ERRORS_CSV_COLUMNS, compare, error_series, fit_order, fit_orders,
                                       order_series, orders_csv_rows, read_errors_csv, sample, write_errors_csv)


def traj(t, **cols):
    return Trajectory(np.asarray(t, float), cols, {k: "rad" for k in cols})


def test_same_grid_errors_are_exact():
    t = np.linspace(0.0, 2.0, 201)
    ref = traj(t, a=np.sin(3 * t), b=np.cos(t))
    e = 1e-3 * np.cos(7 * t) + 2e-4
    res = traj(t, a=np.sin(3 * t) + e, b=np.cos(t))
    table = compare(res, ref)
    assert [q.quantity for q in table] == ["a", "b"]
    # on a coinciding grid nothing is interpolated: exactly numpy's own max/RMS of (res - ref)
    d = res["a"] - ref["a"]
    assert table["a"].max_abs_error == float(np.max(np.abs(d)))
    assert table["a"].rms_error == float(np.sqrt(np.mean(d * d)))
    assert table["a"].t_at_max == 0.0 and table["a"].unit == "rad"
    assert table["b"].max_abs_error == 0.0 and table["b"].rms_error == 0.0
    np.testing.assert_allclose(table["a"].max_abs_error, 1.2e-3, rtol=1e-12)


def test_nested_grids_take_reference_samples_as_they_are():
    # a rough reference (random): any interpolation would show, sampling it at its own times does not
    rng = np.random.default_rng(3)
    t_ref = 1e-4 * np.arange(10001)
    ref = traj(t_ref, a=rng.normal(size=t_ref.size))
    t = 1e-3 * np.arange(1001)  # every result time is a reference time (up to rounding)
    res = traj(t, a=ref["a"][::10].copy())
    assert compare(res, ref)["a"].max_abs_error == 0.0


def test_interpolated_reference_meets_the_cubic_spline_bound_and_order():
    # f = sin(w t) sampled at step h, compared at the midpoints between samples (where a spline is
    # worst).  In the interior the cubic's error is h^4/384 |f''''| at a midpoint (de Boor), below
    # the classical bound (5/384) h^4 max|f''''|, and falls as h^4: fitted order within 0.05 of 4.
    # Near the ends the not-a-knot condition adds O(h^5) terms: there we allow twice the bound.
    w, T = 2.0, 3.0
    hs, errs = [], []
    for n in (31, 61, 121, 241):
        tr = np.linspace(0.0, T, n)
        h = tr[1] - tr[0]
        bound = 5 / 384 * h ** 4 * w ** 4
        ref = traj(tr, a=np.sin(w * tr))
        t = tr[:-1] + h / 2
        assert compare(traj(t, a=np.sin(w * t)), ref)["a"].max_abs_error <= 2 * bound
        t = t[(t > 0.5) & (t < 2.5)]
        err = compare(traj(t, a=np.sin(w * t)), ref)["a"].max_abs_error
        assert err <= bound
        hs.append(h), errs.append(err)
    assert abs(fit_order(hs, errs) - 4.0) < 0.05


def test_nothing_is_extrapolated():
    ref = traj([0.0, 1.0, 2.0, 3.0], a=[0.0, 1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="outside"):
        compare(traj([0.0, 3.5], a=[0.0, 3.5]), ref)
    with pytest.raises(KeyError, match="no column 'b'"):
        compare(traj([0.0, 1.0], a=[0.0, 1.0]), ref, ["b"])
    with pytest.raises(ValueError, match="strictly increasing"):
        sample(traj([0.0, 1.0, 1.0], a=[0, 1, 1]), np.array([0.5]), ["a"])


def test_error_series_is_result_minus_reference():
    t = np.linspace(0, 1, 11)
    e = error_series(traj(t, a=t ** 2 + 0.5), traj(t, a=t ** 2), "a")
    np.testing.assert_array_equal(e, np.full(11, 0.5))


@pytest.mark.parametrize("p", [1.0, 2.0, 3.0, 4.0, 0.5])
def test_fit_order_recovers_known_slopes(p):
    h = np.array([0.1, 0.05, 0.025, 0.0125, 0.00625])
    assert fit_order(h, 3.7 * h ** p) == pytest.approx(p, abs=1e-12)
    # seeded multiplicative noise of +-10 %: the least-squares slope stays within 0.1 of p
    rng = np.random.default_rng(11)
    noisy = 3.7 * h ** p * (1 + 0.1 * rng.uniform(-1, 1, h.size))
    assert fit_order(h, noisy) == pytest.approx(p, abs=0.1)


def test_fit_order_refuses_what_has_no_log():
    with pytest.raises(ValueError, match="> 0"):
        fit_order([0.1, 0.01], [1e-3, 0.0])
    with pytest.raises(ValueError, match="two"):
        fit_order([0.1], [1e-3])
    with pytest.raises(ValueError, match="distinct"):
        fit_order([0.1, 0.1], [1e-3, 2e-3])


def test_errors_csv_round_trip_and_order_series(tmp_path):
    t = np.linspace(0, 1, 101)
    ref = traj(t, a=np.sin(t))
    rows = []
    for solver, p in (("rk4", 4), ("euler", 1)):
        for dt in (0.1, 0.05, 0.025):
            res = traj(t, a=np.sin(t) + dt ** p * t)
            rows += compare(res, ref).rows(method=solver, dt=dt, case="sine")
    path = write_errors_csv(rows, tmp_path / "errors.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "case,method,dt,quantity,unit,max_abs_error,rms_error,t_at_max"
    assert tuple(lines[0].split(",")) == ERRORS_CSV_COLUMNS
    back = read_errors_csv(path)
    assert [{k: r[k] for k in ("dt", "method", "max_abs_error")} for r in back] == \
        [{k: r[k] for k in ("dt", "method", "max_abs_error")} for r in rows]  # repr: exact floats
    series = order_series(back, quantity="a")
    assert set(series) == {"rk4", "euler"}
    steps, errs = series["euler"]
    assert steps.tolist() == [0.025, 0.05, 0.1]
    assert fit_order(*series["rk4"]) == pytest.approx(4.0, abs=1e-9)
    assert fit_order(*series["euler"]) == pytest.approx(1.0, abs=1e-9)
    with pytest.raises(ValueError, match="lacks"):
        write_errors_csv([{k: v for k, v in rows[0].items() if k != "case"}], tmp_path / "e2.csv")


def test_fit_orders_leave_out_steps_at_the_reference_floor():
    """Errors C h^4 that flatten onto a floor of 1e-12: the fit over every step bends below 4, the fit
    above the floor is 4 (a floor of None keeps every step)."""
    hs = [0.01, 0.001, 0.0001]
    errs = [2.0e-6, 2.0e-10, 1.5e-12]  # the last is the reference's own error, not the method's
    rows = [{"case": "c", "method": "rk4", "dt": h, "quantity": "theta1", "max_abs_error": e} for h, e in zip(hs, errs)]
    (plain,) = fit_orders(rows)
    assert plain["fitted_order"] < 3.5 and plain["steps_at_floor"] == []
    (o,) = fit_orders(rows, floors={"theta1": 1e-11})
    assert o["fitted_order"] == pytest.approx(4.0, abs=1e-9)
    assert o["steps_at_floor"] == [0.0001] and o["steps_fitted"] == [0.001, 0.01]
    assert o["orders_between_steps"] == pytest.approx([4.0])
    (none,) = fit_orders(rows, floors={"theta1": 1e-9})  # one step left: no order
    assert none["fitted_order"] is None
    assert orders_csv_rows([o])[0] == {"case": "c", "method": "rk4", "quantity": "theta1", "fitted_order": o["fitted_order"],
                                       "steps_fitted": 2, "steps_at_floor": 1}


def test_max_error_reports_its_time():
    t = np.linspace(0, 2 * math.pi, 1001)
    res = traj(t, a=np.exp(-((t - 2.0) ** 2)))
    ref = traj(t, a=np.zeros_like(t))
    assert compare(res, ref)["a"].t_at_max == pytest.approx(2.0, abs=t[1])
