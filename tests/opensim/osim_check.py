"""Run by the tests in tests/opensim/ in a subprocess (OpenSim and CasADi cannot share a process).

    python osim_check.py REQUEST.json

REQUEST: {"model": path.osim, "coordinates": [OpenSim coordinate path, ...] (the order of q and u below),
          "freeze_splines": true: each SimmSpline transform axis frozen at its value (OpenSim's)
                            at its coordinate's default value                                    (optional)
          "inertias": {body: [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]}: replaced before loading            (optional)
          "forward": {"q0": [...], "u0": [...] (default: the model's defaults), "t_end": T, "dt": DT,
                      "accuracy": A}                                                            (optional)
          "inverse": {"q": [[...]], "u": [[...]], "udot": [[...]]}                             (optional)
          "dynamics": {"q": [[...]], "u": [[...]]}                                              (optional)
          "probe": {"body": name, "q": [...], "coordinate": index}                              (optional)}
Prints one JSON line: forward -> {"time", "q", "u"}; inverse -> {"tau"}; dynamics -> {"M", "bias"}, where
bias is the generalized force OpenSim's inverse dynamics needs at zero acceleration (Coriolis, gravity,
springs: M udot + bias = tau), all in the order of "coordinates"; probe -> {"R", "p", "omega", "omega_fd"}.
"""
import json
import sys

import numpy as np
import opensim as osim

req = json.load(open(sys.argv[1]))
model = osim.Model(req["model"])
if req.get("freeze_splines") or req.get("inertias"):
    # each spline transform axis becomes a Constant at its value at the coordinate's default, by OpenSim's own
    # spline, written into a copy of the file (editing the loaded model in place crashes OpenSim 4.6)
    import xml.etree.ElementTree as ET

    model.initSystem()
    values = {}
    for j in range(model.getJointSet().getSize()):
        cj = osim.CustomJoint.safeDownCast(model.getJointSet().get(j))
        if cj is None:
            continue
        for k in range(6):
            ta = cj.get_SpatialTransform().getTransformAxis(k)
            f = ta.get_function()
            if f.getConcreteClassName() == "SimmSpline":
                c = model.getCoordinateSet().get(ta.get_coordinates(0))
                values[(cj.getName(), ta.getName())] = f.calcValue(osim.Vector(1, c.getDefaultValue()))
    tree = ET.parse(req["model"])
    for jel in tree.getroot().find("Model/JointSet/objects"):
        for ta in jel.findall("SpatialTransform/TransformAxis"):
            key = (jel.get("name"), ta.get("name"))
            if key in values:
                fn = [c for c in ta if c.tag == "SimmSpline"][0]
                ta.remove(fn)
                const = ET.SubElement(ta, "Constant", name="function")
                ET.SubElement(const, "value").text = repr(values[key])
    for bel in tree.getroot().find("Model/BodySet/objects"):
        if bel.get("name") in req.get("inertias", {}):  # a body's inertia replaced: [Ixx Iyy Izz Ixy Ixz Iyz]
            bel.find("inertia").text = " ".join(repr(x) for x in req["inertias"][bel.get("name")])
    tree.write("frozen.osim")
    model = osim.Model("frozen.osim")
state = model.initSystem()
cs = model.getCoordinateSet()
by_path = {cs.get(i).getAbsolutePathString(): cs.get(i) for i in range(cs.getSize())}
coords = [by_path[p] for p in req["coordinates"]]
matter = model.getMatterSubsystem()
# mobility index of each coordinate, so that OpenSim's u order maps to ours
nu = state.getNU()
order = []
for c in coords:
    state.updU().setToZero()
    c.setSpeedValue(state, 1.0)
    u = state.getU().to_numpy()
    order.append(int(np.argmax(np.abs(u))))
state.updU().setToZero()
out = {"n_u": nu}


def set_state(q, u):
    for c, qi, ui in zip(coords, q, u):
        c.setValue(state, float(qi), False)
        c.setSpeedValue(state, float(ui))
    model.realizeDynamics(state)


if "forward" in req:
    f = req["forward"]
    if "q0" in f:
        set_state(f["q0"], f["u0"])  # else the model's default state
    manager = osim.Manager(model)
    manager.setIntegratorMethod(osim.Manager.IntegratorMethod_RungeKuttaMerson)
    manager.setIntegratorAccuracy(f.get("accuracy", 1e-12))
    manager.setIntegratorMaximumStepSize(f.get("max_step", 1e-3))
    state.setTime(0.0)
    manager.initialize(state)
    times = np.arange(0.0, f["t_end"] + 0.5 * f["dt"], f["dt"])
    qs, us = [], []
    for t in times:
        s = manager.integrate(float(t)) if t > 0 else state
        qs.append([c.getValue(s) for c in coords])
        us.append([c.getSpeedValue(s) for c in coords])
    out.update(time=times.tolist(), q=qs, u=us)

solver = osim.InverseDynamicsSolver(model)


def tau_of(q, u, udot):
    set_state(q, u)
    a = np.zeros(nu)
    for k, val in zip(order, udot):
        a[k] = val
    tau = solver.solve(state, osim.Vector.createFromMat(a)).to_numpy()
    return [float(tau[k]) for k in order]


if "inverse" in req:
    r = req["inverse"]
    out["tau"] = [tau_of(q, u, a) for q, u, a in zip(r["q"], r["u"], r["udot"])]

if "dynamics" in req:
    r = req["dynamics"]
    Ms, bias = [], []
    for q, u in zip(r["q"], r["u"]):
        set_state(q, u)
        M = osim.Matrix()
        matter.calcM(state, M)
        M = M.to_numpy()
        Ms.append(M[np.ix_(order, order)].tolist())
        bias.append(tau_of(q, u, np.zeros(len(coords))))
    out.update(M=Ms, bias=bias)

if "probe" in req:
    # a body's pose at q, and its angular velocity for a unit speed of coordinate i: OpenSim's own, and the
    # central difference of OpenSim's orientation
    r = req["probe"]
    body = model.getBodySet().get(r["body"])

    def pose(q):
        set_state(q, np.zeros(len(coords)))
        T = body.getTransformInGround(state)
        return (np.array([[T.R().get(i, j) for j in range(3)] for i in range(3)]),
                np.array([T.p().get(i) for i in range(3)]))

    q, i, h = np.array(r["q"], float), int(r["coordinate"]), r.get("h", 1e-6)
    dq = np.zeros(len(coords))
    dq[i] = h
    W = (pose(q + dq)[0] - pose(q - dq)[0]) @ pose(q)[0].T / (2 * h)
    R, p = pose(q)
    u = np.zeros(len(coords))
    u[i] = 1.0
    set_state(q, u)
    w = body.getAngularVelocityInGround(state)
    out.update(R=R.tolist(), p=p.tolist(), omega=[w.get(k) for k in range(3)],
               omega_fd=[W[2, 1], W[0, 2], W[1, 0]])

print(json.dumps(out))
