"""One walking step, with and without a backpack: the schedule, periodicity, Pinocchio's RNEA, body weight."""

import casadi as ca
import numpy as np
import pytest

from equipoise.dynamics import kernel as K
from equipoise.model.human import human
from equipoise.prediction import walk_task as W

N = 10  # intervals: small and fast; the samples are the nodes and the Hermite-Simpson midpoints
G = 9.81


def _solve(equipment):
    pr = W.step_problem(W.step_system(equipment=equipment))
    times = np.linspace(0.0, pr.horizon, 2 * N + 1)
    return pr, W.predict_step(pr, intervals=N, output_times=times)


@pytest.fixture(scope="module")
def pack():
    return _solve("backpack")


@pytest.fixture(scope="module")
def bare():
    return _solve("none")


def _total_mass(system):
    return sum(b.inertial.mass for b in system.model.bodies)


def _site(body, name, q):
    return np.asarray(ca.DM(K.site_kinematics(body, name, ca.DM(q)).p_WS)).ravel()


def test_two_legged_body_has_one_leg_masses_per_side():
    """Each leg carries one leg's de Leva masses: the two-legged body's legs sum to the lumped leg's."""
    kw = dict(height=1.78, mass=75.0, sex="male", plane="sagittal", base="floating")
    two, one = human(legs="both", **kw), human(**kw)
    mass = {b.name: b.inertial.mass for b in two.bodies}
    lumped = {b.name: b.inertial.mass for b in one.bodies}
    for seg in ("thigh", "shank", "foot"):
        assert mass[seg + "_r"] == mass[seg + "_l"]
        assert abs(mass[seg + "_r"] + mass[seg + "_l"] - lumped[seg]) <= 1e-12 * lumped[seg]
    assert abs(sum(mass.values()) - 75.0) <= 1e-12 * 75.0
    with pytest.raises(ValueError, match="legs='both'"):
        human(legs="both", height=1.78, mass=75.0, sex="male")  # the foot-fixed base cannot stand on two feet


@pytest.mark.parametrize("which", ["pack", "bare"])
def test_step_keeps_the_schedule_and_repeats(which, request):
    """Stance heel and toe do not move (1e-8 m) and the ground only pushes, within friction; the swinging
    foot stays above the floor; the final state is the initial one mirrored, one step ahead (1e-8)."""
    pr, r = request.getfixturevalue(which)
    assert r.status == "success"
    tr, body = r.trajectory, pr.system.primary
    names = body.coordinate_names
    P = pr.contacts.points_W(body)
    for k in range(tr.time.size):
        q = np.array([tr[c][k] for c in names])
        assert np.max(np.abs(_site(body, "heel_r", q)[:2] - P[0, :2])) <= 1e-8
        assert abs(_site(body, "toe_r", q)[1] - P[1, 1]) <= 1e-8
        assert min(_site(body, "heel_l", q)[1], _site(body, "toe_l", q)[1]) >= -1e-8
    for s in ("heel_r", "toe_r"):
        fx, fy = tr[f"contact.{s}.Fx"], tr[f"contact.{s}.Fy"]
        assert np.all(fy >= -1e-8) and np.all(np.abs(fx) <= W.FRICTION * fy + 1e-6)
    per = pr.periodic
    L = W.step_length(pr)
    assert abs(L - W.SPEED_M_S * W.STEP_S) <= 1e-12
    for c in pr.system.coordinate_names:
        s = per.swap.get(c, c)
        assert abs(tr[c][-1] - tr[s][0] - per.shift.get(c, 0.0)) <= 1e-8
        assert abs(tr[c + "_dot"][-1] - tr[s + "_dot"][0]) <= 1e-8
    # the midpoint controls are the nodes' mean: no alternation between nodes and midpoints
    for c in [f"tau_{c}" for c in pr.coordinates] + pr.contacts.force_names():
        x = tr[c]
        assert np.max(np.abs(x[1::2] - 0.5 * (x[0:-1:2] + x[2::2]))) <= 1e-8 * max(1.0, np.max(np.abs(x)))
    q_mid = np.array([tr[c][N] for c in names])  # mid-step
    assert min(_site(body, "heel_l", q_mid)[1], _site(body, "toe_l", q_mid)[1]) >= W.CLEARANCE - 1e-8


def test_step_torques_match_pinocchio_with_the_contact_forces(pack):
    """Pinocchio's RNEA on the predicted motion of body and pack, with the predicted heel and toe forces
    applied, gives the predicted joint torques, zero on the floating base, and the pack's passive spring
    and damper forces (1e-6 relative)."""
    pin = pytest.importorskip("pinocchio")
    from equipoise.export.pinocchio import to_pinocchio

    pr, r = pack
    system, tr = pr.system, r.trajectory
    ex = to_pinocchio(system.model)
    data = ex.model.createData()
    names = system.coordinate_names
    e = system.equipment[0]
    sl = system.equipment_slice(e.name)
    worst, scale = 0.0, 0.0
    for k in range(tr.time.size):
        q, v, a = (np.array([tr[c + s][k] for c in names]) for s in ("", "_dot", "_ddot"))
        qp = ex.q_to_pin(q)
        pin.framesForwardKinematics(ex.model, data, qp)
        fext = [pin.Force.Zero() for _ in range(ex.model.njoints)]
        for s in pr.contacts.sites:
            fid = ex.site_frames[s]
            jid = ex.model.frames[fid].parentJoint
            F = np.array([tr[f"contact.{s}.Fx"][k], tr[f"contact.{s}.Fy"][k], 0.0])
            p = data.oMf[fid].translation
            fext[jid] += data.oMi[jid].actInv(pin.Force(F, np.cross(p, F)))  # world force at p, in joint axes
        tau_pin = ex.v_from_pin(pin.rnea(ex.model, data, qp, ex.v_to_pin(v), ex.v_to_pin(a), fext))
        passive = -(e.k * q[sl]) - (e.c * v[sl])
        tau_pred = np.r_[[tr[f"tau_{c}"][k] for c in pr.coordinates], passive]
        worst = max(worst, float(np.max(np.abs(tau_pin - tau_pred))))
        scale = max(scale, float(np.max(np.abs(tau_pin))))
    assert worst <= 1e-6 * scale


@pytest.mark.parametrize("which", ["pack", "bare"])
def test_mean_vertical_ground_reaction_is_the_weight(which, request):
    """Over a periodic step the centre of mass ends as fast as it starts, so the ground's mean vertical push
    is the weight of body and pack.  At each sample the base rows make the forces Newton's exactly; their
    mean by Simpson's rule misses the weight by the transcription's error in the centre of mass's momentum,
    0.7 % on this coarse grid (0.04 % at 24 intervals): 1.5e-2 relative."""
    pr, r = request.getfixturevalue(which)
    tr = r.trajectory
    h = pr.horizon / N
    w = np.zeros(2 * N + 1)
    w[0::2], w[1::2] = h / 3, 4 * h / 6  # Simpson per interval: h/6 (1, 4, 1), shared nodes
    w[2:-1:2] = h / 3
    w[0] = w[-1] = h / 6
    Fy = tr["contact.heel_r.Fy"] + tr["contact.toe_r.Fy"]
    weight = _total_mass(pr.system) * G
    assert abs(w @ Fy / pr.horizon - weight) <= 1.5e-2 * weight


def _replay(pr, r, *, force_scale=1.0):
    """Simulate the predicted torques and contact forces (CVODES, 1e-12) from each node to the next; return, per
    interval, the mass-weighted RMS distance (m) between the replayed and the predicted centres of mass of every
    body, and the worst error of the pelvis's translation (m).  The controls are the transcription's (quadratic
    through node, midpoint and node); the heel and toe forces push, in world axes, on the simulated body."""
    from equipoise.dynamics.records import Wrench
    from equipoise.prediction.collocation import HermiteSimpson
    from equipoise.prediction.coupling import Simultaneous
    from equipoise.prediction.formulation import Formulation

    system, model = pr.system, pr.system.model
    form = Formulation(pr, HermiteSimpson(N, interpolate_controls=True), Simultaneous())
    ts, h = form.grid.times, form.grid.h
    q, v, _, u = form.grid.unpack(r.w).at(ts)
    n, m = system.nq, system.primary.nq
    x, t, U = ca.SX.sym("x", 2 * n), ca.SX.sym("t"), ca.SX.sym("U", u.shape[0], 3)
    s = t / h
    uu = (2 * s - 1) * (s - 1) * U[:, 0] + 4 * s * (1 - s) * U[:, 1] + s * (2 * s - 1) * U[:, 2]
    wr = {site: Wrench(ca.vertcat(uu[m + 2 * k], uu[m + 2 * k + 1], 0), ca.SX.zeros(3))
          for k, site in enumerate(pr.contacts.sites)}
    acc = K.forward_dynamics(model, x[:n], x[n:], ca.vertcat(uu[:m], ca.SX.zeros(n - m)), wrenches=wr)
    step = ca.integrator("step", "cvodes", {"x": x, "t": t, "p": ca.vec(U), "ode": ca.vertcat(x[n:], acc)}, 0.0, h,
                         {"abstol": 1e-12, "reltol": 1e-12})
    qs = ca.SX.sym("q", n)
    fk = K.forward_kinematics(model, qs)
    coms = ca.Function("coms", [qs], [ca.horzcat(*[fk.p_WB[i] + ca.mtimes(fk.R_WB[i], ca.DM(b.inertial.com))
                                                   for i, b in enumerate(model.bodies)])])
    mass = np.array([b.inertial.mass for b in model.bodies])
    pelvis = [system.coordinate_names.index(c) for c in ("pelvis_tx", "pelvis_ty")]
    rms, pel = [], []
    for k in range(N):
        Uk = u[:, 2 * k:2 * k + 3].copy()
        Uk[m:] *= force_scale
        xf = np.asarray(step(x0=np.r_[q[:, 2 * k], v[:, 2 * k]], p=Uk.ravel(order="F"))["xf"]).ravel()
        d = np.asarray(coms(xf[:n])) - np.asarray(coms(q[:, 2 * k + 2]))
        rms.append(float(np.sqrt(np.sum(mass * np.sum(d ** 2, axis=0)) / mass.sum())))
        pel.append(float(np.max(np.abs(xf[pelvis] - q[pelvis, 2 * k + 2]))))
    return np.array(rms), np.array(pel)


@pytest.mark.parametrize("which", ["pack", "bare"])
def test_replay_reproduces_the_step_within_the_transcription_error(which, request):
    """The predicted torques and contact forces, simulated forward interval by interval (open loop the body
    standing on prescribed forces is unstable, so from each node to the next), move the body's mass where the
    prediction has it: the mass-weighted RMS error of the bodies' centres of mass stays within 1 cm and the
    pelvis within 3 mm per interval.  That is Hermite-Simpson's error on this coarse grid, measured on the bare
    step by the same replay: 3.4 cm at 6 intervals, 2.4 cm at 8, 4.7 mm at 10, 3.8 mm at 12 (each grid reaches
    its own local minimum, so the fall is not a clean power of h); the pack's step at 10: 7.7 mm (pelvis
    1.1 mm).  Per
    coordinate the light distal joints and the stance ankle (a foot held only by prescribed forces) drift
    most: a 1 % change of the contact forces doubles the ankle's error.  The replay sees the forces: scaled by
    1.05 or 0.95 they move the body's mass at least twice as far."""
    pr, r = request.getfixturevalue(which)
    rms, pel = _replay(pr, r)
    assert rms.max() <= 1e-2 and pel.max() <= 3e-3, (rms, pel)
    for scale in (1.05, 0.95):
        assert _replay(pr, r, force_scale=scale)[0].max() >= 2.0 * rms.max()


def test_step_input_errors():
    with pytest.raises(ValueError, match="equipment"):
        W.step_system(equipment="sledge")
    with pytest.raises(ValueError, match="speed"):
        W.step_problem(speed=-1.0)
    with pytest.raises(ValueError, match="even"):
        W.predict_step(W.step_problem(), intervals=5)


def test_predict_human_step_cli_writes_the_step_and_refuses_bad_options(tmp_path):
    """``equipoise predict human-step`` writes the run folder with the contact forces and the mean vertical
    reaction (the weight, within the transcription's error); bad equipment and odd grids exit 2."""
    import json

    from typer.testing import CliRunner

    from equipoise.cli import app

    runner = CliRunner()
    r = runner.invoke(app, ["predict", "human-step", "--equipment", "helmet", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--equipment" in r.output
    r = runner.invoke(app, ["predict", "human-step", "--intervals", "7", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "even" in r.output
    out = tmp_path / "step"
    r = runner.invoke(app, ["predict", "human-step", "--intervals", str(N), "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "success" and s["equipment"] == "none"
    assert abs(s["mean_vertical_reaction_N"] - s["weight_N"]) <= 1.5e-2 * s["weight_N"]
    assert "contact.heel_r.Fy" in (out / "trajectory.csv").read_text().splitlines()[0]


def test_periodic_refuses_unknown_coordinates_and_a_swap_that_is_no_permutation():
    from dataclasses import replace

    from equipoise.errors import InvalidProblemError
    from equipoise.prediction.problem import Periodic

    pr = W.step_problem()
    with pytest.raises(InvalidProblemError) as e:
        replace(pr, periodic=Periodic({"hip_r": "hip_l"}, {"pelvis_tz": 1.0}))
    msg = str(e.value)
    assert "periodic.swap: must be a permutation" in msg and "periodic.shift.pelvis_tz" in msg
    with pytest.raises(InvalidProblemError, match="periodic.swap.hip_r: no coordinate 'hip_x'"):
        replace(pr, periodic=Periodic({"hip_r": "hip_x", "hip_x": "hip_r"}))


def test_a_step_folder_rebuilds_the_two_legged_body_with_its_pack():
    from equipoise.cli.common import resolve_record

    t = resolve_record({"label": "x", "case": None, "variant": None, "human_task": "human-step",
                        "equipment": "backpack", "mass": 80.0})
    assert [e.name for e in t.system.equipment] == ["backpack"]
    assert "hip_l" in t.system.primary.coordinate_names
    assert t.system.primary.total_mass() == pytest.approx(80.0)
