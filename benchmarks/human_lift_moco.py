"""The box lift solved by equipoise and by OpenSim Moco on the same model: times and objectives side by side.

The bare box lift (:func:`~equipoise.prediction.human_tasks.box_lift_problem`: the
sagittal de Leva body on its feet, a 10 kg box in the hands, 0.2 m to 1.0 m in 1.5 s)
is exported with :func:`~equipoise.export.osim.write_osim` and solved by Moco
(``MocoCasADiSolver``) with a ``CoordinateActuator`` (optimal force 1 N·m) on every
joint, in a subprocess: OpenSim and CasADi cannot share a process.  Both solvers
get Hermite–Simpson with 20 intervals, IPOPT, the same squat start (the states of
:func:`~equipoise.prediction.human_tasks.strategy_guess`; Moco's torques start at
zero) and the same objective ``Σ∫ tau² dt + w Σ∫ a² dt`` (Moco's ``MocoControlGoal``
and its implicit-mode acceleration term, ``w = ACCELERATION_WEIGHT``).  Moco's
Hermite–Simpson interpolates the controls at each interval's midpoint (its default);
equipoise's box lift leaves them free, so equipoise solves both ways: its own
transcription, and Moco's (``HermiteSimpson(interpolate_controls=True)``), the
like-for-like problem whose objective Moco's should match.

What Moco states as equipoise does: the joint ranges and ``|q̇| <= MAX_RATE`` (simple
bounds, so at every collocation point), at rest at both ends (``q̇ = 0`` as bounds,
``q̈ = 0`` as endpoint constraints on each coordinate's acceleration), the hands at
the start and end positions (endpoint constraints on the ``hand`` marker), the head
above 45 % of stature and the hands 0.15 m ahead of the belly (path constraints on
marker outputs).  What differs: the ground.  equipoise keeps the welded feet's
reaction physical (unilateral normal force, friction cone, centre of pressure between
heel and toe); a welded joint's reaction is not a quantity a Moco path constraint
can bound, so Moco's feet are glued.  Each solution is therefore also checked
against the ground constraints by equipoise (the reaction of Moco's motion and
torques), and both objectives are recomputed the same way from each solution's own
samples.

Timed: the solve call alone on each side (equipoise ``predict``, its NLP build
included; Moco ``study.solve()``, its problem build included, OpenSim's import and
model loading not), CPU time of the solving process (``time.process_time``) and
wall time, interleaved, ``ROUNDS`` rounds, the best kept; the load average is
printed (the machine is shared).  Moco gets ``MOCO_TIME_LIMIT_S`` of wall time and
``MOCO_MAX_ITERATIONS`` iterations; a solve that does not converge is reported as such.

Run: ``python benchmarks/human_lift_moco.py`` (needs the ``opensim`` extra); ``--from-equipoise``
also starts Moco at equipoise's optimum (states and torques), a check that the two
problem statements agree: a solver started at the other's optimum should stay there.
"""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROUNDS = 3  # equipoise's solves; Moco solves once, between the first and the second (minutes a solve)
INTERVALS = 20
MOCO_TIME_LIMIT_S = 1200
MOCO_MAX_ITERATIONS = 3000


# -- the Moco side: run in a child process, imports OpenSim only -------------------------------------------------

def moco_child(request_path: str) -> None:
    import numpy as np
    import opensim as osim

    req = json.loads(Path(request_path).read_text())
    model = osim.Model(req["osim"])
    cs = model.getCoordinateSet()
    for name, path in req["coordinates"].items():
        act = osim.CoordinateActuator(path.rsplit("/", 1)[-1])
        act.setName(f"tau_{name}")
        act.setOptimalForce(1.0)
        act.setMinControl(-1e4)
        act.setMaxControl(1e4)
        model.addForce(act)
    model.finalizeConnections()
    study = osim.MocoStudy()
    problem = study.updProblem()
    problem.setModelAsCopy(model)
    T = req["horizon"]
    problem.setTimeBounds(0.0, T)
    for name, path in req["coordinates"].items():
        lo, hi = req["limits"][name]
        problem.setStateInfo(f"{path}/value", [lo, hi])
        problem.setStateInfo(f"{path}/speed", [-req["max_rate"], req["max_rate"]], 0.0, 0.0)
    for name in req["coordinates"]:
        problem.setControlInfo(f"/forceset/tau_{name}", [-1e4, 1e4])
    effort = osim.MocoControlGoal("effort", 1.0)
    effort.setExponent(2)
    problem.addGoal(effort)

    def endpoint(cls, label, output, index, value):
        g = cls(label)
        g.setOutputPath(output)
        if index is not None:
            g.setOutputIndex(index)
        g.setExponent(1)
        g.setMode("endpoint_constraint")
        bounds = osim.StdVectorMocoBounds()
        bounds.append(osim.MocoBounds(value, value))
        g.setEndpointConstraintBounds(bounds)
        problem.addGoal(g)

    for cls, when, (x, y) in ((osim.MocoInitialOutputGoal, "start", req["start"]),
                              (osim.MocoFinalOutputGoal, "end", req["end"])):
        endpoint(cls, f"hand_x_{when}", "/markerset/hand|location", 0, x)
        endpoint(cls, f"hand_y_{when}", "/markerset/hand|location", 1, y)
        if req["still"]:
            for name, path in req["coordinates"].items():
                endpoint(cls, f"still_{name}_{when}", f"{path}|acceleration", None, 0.0)
    head = osim.MocoOutputBoundConstraint()
    head.setName("head_height")
    head.setOutputPath("/markerset/head_top|location")
    head.setOutputIndex(1)
    head.setLowerBound(osim.Constant(req["head_above"]))
    problem.addPathConstraint(head)
    ahead = osim.MocoOutputBoundConstraint()
    ahead.setName("box_ahead")
    ahead.setOutputPath("/markerset/hand|location")
    ahead.setSecondOutputPath("/markerset/pelvis_belt|location")
    ahead.setOperation("subtraction")
    ahead.setOutputIndex(0)
    ahead.setLowerBound(osim.Constant(req["box_ahead"]))
    problem.addPathConstraint(ahead)

    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(req["intervals"])
    solver.set_transcription_scheme("hermite-simpson")
    solver.set_multibody_dynamics_mode("implicit")
    solver.set_minimize_implicit_multibody_accelerations(True)
    solver.set_implicit_multibody_accelerations_weight(req["acceleration_weight"])
    # tolerances: Moco's defaults (IPOPT's: tol 1e-8, constr_viol_tol 1e-4)
    solver.set_optim_max_iterations(req["max_iterations"])
    solver.set_parallel(0)  # one thread, as equipoise's IPOPT
    solver.set_verbosity(int(req.get("verbosity", 0)))
    # Moco's derivatives are finite differences through OpenSim: an exact Hessian would be second differences
    solver.set_optim_hessian_approximation("limited-memory")
    guess = solver.createGuess()
    guess.resampleWithNumTimes(len(req["guess"]["time"]))
    g_t = np.asarray(req["guess"]["time"])
    guess.setTime(osim.Vector.createFromMat(g_t))
    for name, path in req["coordinates"].items():
        guess.setState(f"{path}/value", osim.Vector.createFromMat(np.asarray(req["guess"]["q"][name])))
        guess.setState(f"{path}/speed", osim.Vector.createFromMat(np.asarray(req["guess"]["v"][name])))
        if "tau" in req["guess"]:
            guess.setControl(f"/forceset/tau_{name}", osim.Vector.createFromMat(np.asarray(req["guess"]["tau"][name])))
    solver.setGuess(guess)
    c0, w0 = time.process_time(), time.perf_counter()
    sol = study.solve()
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    ok = sol.success()
    sol.unseal()
    out = {"success": bool(ok), "status": sol.getStatus(), "objective": sol.getObjective(),
           "iterations": sol.getNumIterations(), "cpu_s": cpu, "wall_s": wall,
           "time": np.asarray(sol.getTimeMat()).ravel().tolist()}
    states = {n: np.asarray(sol.getStateMat(n)).ravel() for n in sol.getStateNames()}
    out["q"] = {name: states[f"{path}/value"].tolist() for name, path in req["coordinates"].items()}
    out["v"] = {name: states[f"{path}/speed"].tolist() for name, path in req["coordinates"].items()}
    out["tau"] = {name: np.asarray(sol.getControlMat(f"/forceset/tau_{name}")).ravel().tolist()
                  for name in req["coordinates"]}
    derivs = list(sol.getDerivativeNames())
    out["a"] = {name: np.asarray(sol.getDerivativeMat(f"{path}/accel")).ravel().tolist()
                for name, path in req["coordinates"].items() if f"{path}/accel" in derivs}
    print(json.dumps(out))


# -- the equipoise side: the parent ------------------------------------------------------------------------------

def timed(fn):
    c, w = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c, time.perf_counter() - w


def run_moco(request: Path, timeout: float) -> dict:
    c0 = os.times()
    try:
        got = subprocess.run([sys.executable, __file__, "--moco", str(request)], capture_output=True, text=True,
                             timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"success": False, "status": f"killed after {timeout:g} s (the time limit)"}
    c1 = os.times()
    if got.returncode != 0:
        return {"success": False, "status": f"exit {got.returncode}: {got.stderr.strip()[-800:]}"}
    out = json.loads(got.stdout.strip().splitlines()[-1])
    out["process_cpu_s"] = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
    return out


def integrals(time_s, tau, a) -> tuple[float, float]:
    """``Σ∫ tau² dt`` and ``Σ∫ a² dt`` by the trapezoidal rule on the solution's own samples."""
    import numpy as np

    t = np.asarray(time_s)

    def trap(y):
        y = np.asarray(y) ** 2
        return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))

    return sum(trap(v) for v in tau.values()), sum(trap(v) for v in a.values())


def ground_check(system, res: dict) -> dict:
    """equipoise's ground constraints on a solution: min vertical force, max |Fx|/Fy, CoP against the foot."""
    import casadi as ca
    import numpy as np

    from equipoise.dynamics import kernel as K
    from equipoise.prediction.contact import ground_reaction
    from equipoise.results.trajectory import Trajectory

    t = np.asarray(res["time"])
    cols = {}
    for name in system.coordinate_names:
        cols[name], cols[name + "_dot"] = np.asarray(res["q"][name]), np.asarray(res["v"][name])
        a = res["a"].get(name)
        cols[name + "_ddot"] = np.asarray(a) if a is not None else np.gradient(cols[name + "_dot"], t)
        cols["tau_" + name] = np.asarray(res["tau"][name])
    g = ground_reaction(system, Trajectory(t, cols))
    foot = [float(np.asarray(ca.DM(K.site_kinematics(system.primary, s, ca.DM.zeros(system.primary.nq)).p_WS))[0, 0])
            for s in ("heel", "toe")]  # the feet are welded: where they stand does not move
    return {"foot_x_m": foot, "Fy_min_N": float(np.min(g["Fy"])),
            "friction_max": float(np.max(np.abs(g["Fx"]) / g["Fy"])),
            "cop_x_m": [float(np.min(g["cop_x"])), float(np.max(g["cop_x"]))]}


def main() -> None:
    import numpy as np

    from equipoise.export.osim import osim_coordinates, write_osim
    from equipoise.prediction import human_tasks as H
    from equipoise.prediction.collocation import HermiteSimpson
    from equipoise.prediction.constraints import StillAt
    from equipoise.prediction.solve import predict

    print(f"load average {os.getloadavg()[0]:.2f} (2 cores, shared)")
    system = H.lift_system(equipment="none")
    problem = H.box_lift_problem(system)
    guess = H.strategy_guess(problem, "squat")
    stature = 1.78  # the default body's (head_top standing, checked below)
    tmp = Path(tempfile.mkdtemp(prefix="lift-moco-"))
    osim_path = write_osim(system, tmp / "lift.osim")
    names = list(system.coordinate_names)
    request = {"osim": str(osim_path), "coordinates": {c: p for c, p in osim_coordinates(system.model).items()},
               "limits": {c: list(H.JOINT_LIMITS[c]) for c in names}, "max_rate": H.MAX_RATE,
               "horizon": problem.horizon, "intervals": INTERVALS, "start": list(H.BOX_START),
               "end": list(H.BOX_END), "head_above": H.HEAD_ABOVE * stature, "box_ahead": H.BOX_AHEAD,
               "acceleration_weight": H.ACCELERATION_WEIGHT,
               "still": any(isinstance(c, StillAt) for c in problem.path_constraints),
               "max_iterations": MOCO_MAX_ITERATIONS,
               "guess": {"time": guess.time.tolist(), "q": {c: guess[c].tolist() for c in names},
                         "v": {c: guess[c + "_dot"].tolist() for c in names}}}
    req_path = tmp / "request.json"
    req_path.write_text(json.dumps(request))
    print(f"box lift, no backpack: {len(names)} body DOF, Hermite-Simpson {INTERVALS}, squat start; "
          f"Moco in a subprocess (limit {MOCO_TIME_LIMIT_S} s, {MOCO_MAX_ITERATIONS} iterations)")
    variants = {"equipoise": HermiteSimpson(INTERVALS),  # the box lift's own transcription
                "equipoise, Moco's transcription": HermiteSimpson(INTERVALS, interpolate_controls=True)}
    best = {k: (np.inf, np.inf) for k in [*variants, "Moco"]}
    results, moco = {}, {}
    for r in range(ROUNDS):
        for k, tr_k in variants.items():
            results[k], c1, w1 = timed(lambda: predict(problem, transcription=tr_k, guess=guess))
            best[k] = min(best[k], (c1, w1))
            print(f"  round {r + 1}: {k}: predict {c1:.2f} s CPU {w1:.2f} s wall, {results[k].iterations} "
                  f"iterations, {results[k].status}, objective {results[k].objective:.6g}; "
                  f"load {os.getloadavg()[0]:.2f}", flush=True)
        if r == 0:
            moco = run_moco(req_path, MOCO_TIME_LIMIT_S)
            if "cpu_s" in moco:
                best["Moco"] = (moco["cpu_s"], moco["wall_s"])
            print("  round 1: Moco solve " + (
                f"{moco['cpu_s']:.2f} s CPU {moco['wall_s']:.2f} s wall, {moco['iterations']} iterations, "
                f"{moco['status']}, objective {moco['objective']:.6g} (the whole subprocess: "
                f"{moco['process_cpu_s']:.2f} s CPU)" if "cpu_s" in moco else moco["status"])
                  + f"; load {os.getloadavg()[0]:.2f}", flush=True)
    if "--from-equipoise" in sys.argv:  # the statements agree if Moco, started at equipoise's optimum, stays there
        tr = results["equipoise, Moco's transcription"].trajectory
        request["guess"] = {"time": tr.time.tolist(), "q": {c: tr[c].tolist() for c in names},
                            "v": {c: tr[c + "_dot"].tolist() for c in names},
                            "tau": {c: tr["tau_" + c].tolist() for c in names}}
        req_path.write_text(json.dumps(request))
        warm = run_moco(req_path, MOCO_TIME_LIMIT_S)
        print("  Moco from equipoise's optimum (Moco's transcription): " + (
            f"{warm['status']}, objective {warm['objective']:.6g} after {warm['iterations']} iterations, "
            f"{warm['cpu_s']:.2f} s CPU" if "cpu_s" in warm else warm["status"]), flush=True)
    rows = []
    for k, res in results.items():
        tr = res.trajectory
        sol = {"time": tr.time.tolist(), "q": {c: tr[c].tolist() for c in names},
               "v": {c: tr[c + "_dot"].tolist() for c in names}, "a": {c: tr[c + "_ddot"].tolist() for c in names},
               "tau": {c: tr["tau_" + c].tolist() for c in names}}
        rows.append((k, sol, res.objective, res.status))
    if "time" in moco:
        rows.append(("Moco", moco, moco["objective"], moco["status"]))
    for label, sol, J, status in rows:
        e, a = integrals(sol["time"], sol["tau"], sol["a"])
        g = ground_check(system, sol)
        print(f"  {label}: {status}, objective {J:.6g} (recomputed: Σ∫τ² {e:.6g} + w Σ∫a² {a:.4g}), "
              f"posture "
              f"{'squat' if sol['q']['knee'][0] > 0.8 else 'stoop'}; ground: Fy >= {g['Fy_min_N']:.0f} N, "
              f"|Fx|/Fy <= {g['friction_max']:.2f} (μ {H.FRICTION}), CoP x in [{g['cop_x_m'][0]:.3f}, "
              f"{g['cop_x_m'][1]:.3f}] m (foot {g['foot_x_m'][0]:.3f} to {g['foot_x_m'][1]:.3f} m)")
    print("  best: " + "; ".join(f"{k} {c:.2f} s CPU {w:.2f} s wall" if np.isfinite(c) else f"{k} did not finish"
                                 for k, (c, w) in best.items()))

if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--moco":  # the child
        moco_child(sys.argv[2])
    else:
        main()
