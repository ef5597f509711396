"""Run by tests/mocap/test_opensim_states.py in a subprocess (OpenSim and CasADi cannot share a process):
load a states file with MocoTrajectory and StatesTrajectory.createFromStatesTable, print what they read as JSON."""
import sys, json, math
import opensim as osim
path = sys.argv[1]
coords = json.loads(sys.argv[2])  # [[joint, coord, kind], ...]
traj = osim.MocoTrajectory(path)
out = {"states": list(traj.getStateNames()), "n_controls": traj.getNumControls()}
st = traj.getStatesTrajectory().to_numpy()
out["states_values"] = st.tolist()
out["time"] = traj.getTime().to_numpy().tolist()
# a model with those coordinates, for StatesTrajectory
m = osim.Model()
parent = m.getGround()
for j, c, kind in coords:
    b = osim.Body(j + "_b", 1.0, osim.Vec3(0), osim.Inertia(0.1, 0.1, 0.1))
    m.addBody(b)
    J = (osim.PinJoint if kind == "hinge" else osim.SliderJoint)(j, parent, osim.Vec3(0), osim.Vec3(0), b, osim.Vec3(0), osim.Vec3(0))
    J.upd_coordinates(0).setName(c)
    m.addJoint(J)
    parent = b
m.finalizeConnections()
m.initSystem()
table = osim.TimeSeriesTable(path)
sts = osim.StatesTrajectory.createFromStatesTable(m, table)
speeds, qs = [], []
for i in range(sts.getSize()):
    s = sts.get(i)
    speeds.append(list(s.getU().to_numpy()))
    qs.append(list(s.getQ().to_numpy()))
out["u"] = speeds
out["q"] = qs
out["nan_speed"] = any(math.isnan(x) for row in speeds for x in row)
print(json.dumps(out))
