"""FMI both ways: an item exported as an FMI 3 or FMI 2 FMU (checked by FMPy), and FMUs as equipment in co-simulation.

The round trip (export, import, co-simulate) must equal the native co-simulation to 1e-12 under every
scheme; the standalone FMU must follow the closed-form solution of its spring-mass-damper.  One FMU per FMI
version is built per test session (a fixture); the variants (no state get/set, another mapping) rewrite its XML.
"""

import shutil
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from equipoise.cases import get_case  # noqa: E402
from equipoise.codegen.cache import find_compiler  # noqa: E402
from equipoise.coupling import cosimulate  # noqa: E402
from equipoise.errors import FmuError, UnsupportedEquipmentError  # noqa: E402
from equipoise.fmi import FmuEquipment, export_fmu  # noqa: E402
from equipoise.simulation import simulate  # noqa: E402
from equipoise.system.assembly import assemble  # noqa: E402

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="building an FMU needs a C compiler")

T, DT = 0.2, 1e-3
BODY = ["theta1", "theta1_dot", "theta2", "theta2_dot", "smd.Fx", "smd.Fy", "smd.Fz", "smd.Mx", "smd.My", "smd.Mz"]


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """The two-link case's spring-mass-damper as an FMI 3 and an FMI 2 FMU, built once."""
    case, d = get_case("two-link-smd"), tmp_path_factory.mktemp("fmu")
    return case, {v: export_fmu(case.system, "smd", d / f"smd{v}.fmu", fmi_version=v) for v in (3, 2)}


@pytest.fixture
def smd_fmu(built):
    return built[0], built[1][3]


def _variant(src, dst, **replace):
    """A copy of FMU ``src`` whose modelDescription.xml has each ``old`` text replaced."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for old, new in replace.values():
                    assert old in text
                    text = text.replace(old, new)
                data = text.encode()
            zout.writestr(item, data)
    return dst


def _fmu_system(case, path, **mapping):
    item = FmuEquipment("smd", case.system.equipment[0].site, fmu=path, **mapping)
    sysf = assemble(case.system.primary, [item])
    m, n = case.system.primary.nq, case.system.nq
    return sysf, sysf.initial_state(case.x0[:m], case.x0[n:n + m])


def _max_diff(a, b):
    return max(float(np.max(np.abs(np.asarray(a.columns[k]) - np.asarray(b.columns[k])))) for k in BODY)


@pytest.mark.parametrize("version", [3, 2])
def test_exported_fmu_passes_fmpy_validation(built, version):
    from fmpy.validation import validate_fmu

    path = built[1][version]
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == f"{version}.0" and md.coSimulation.canGetAndSetFMUstate
    names = {v.name for v in md.modelVariables}
    assert {"a_WS_x", "f_W_y", "n_W_z", "energy", "dissipated_work", "q.smd.r"} <= names
    assert ("der3_alpha_WS_z" in names) == (version == 3)  # FMI 2 takes input derivatives by its API


def test_fmpy_master_runs_the_fmu_standalone_against_the_closed_form(smd_fmu):
    """Site at rest but accelerating at a = 2 m/s² along the spring axis, gravity across it:
    m r'' + c r' + k r = −m a, from rest; its exact solution by the matrix exponential."""
    from scipy.linalg import expm

    _, path = smd_fmu
    res = fmpy.simulate_fmu(str(path), stop_time=0.1, step_size=1e-3, output_interval=1e-3,
                            start_values={"a_WS_x": 2.0}, output=["q.smd.r", "v.smd.r", "f_W_x"])
    m, k, c, a = 0.2, 1000.0, 30.0, 2.0
    A = np.array([[0.0, 1.0], [-k / m, -c / m]])
    x_eq = np.array([-m * a / k, 0.0])
    exact = np.array([x_eq + expm(A * t) @ (np.zeros(2) - x_eq) for t in res["time"]])
    assert np.max(np.abs(res["q.smd.r"] - exact[:, 0])) < 1e-9 * 1e3 * abs(x_eq[0])  # RK4 at h = 1e-3
    assert np.max(np.abs(res["v.smd.r"] - exact[:, 1])) < 1e-5
    # the force on the body: minus the force carrying the mass, −m (a + r'') = k r + c r'
    assert np.max(np.abs(res["f_W_x"] - (k * exact[:, 0] + c * exact[:, 1]))) < 1e-3 * m * a


@pytest.mark.parametrize("version, scheme", [(3, "zoh"), (3, "zoh-gauss-seidel"), (3, "iterate2-aitken"),
                                             (3, "implicit3-c1"), (2, "zoh"), (2, "implicit3-c1")])
def test_round_trip_equals_the_native_cosimulation(built, version, scheme):
    case, path = built[0], built[1][version]
    sysf, x0f = _fmu_system(case, path)
    native = cosimulate(case.system, case.x0, t_end=T, dt=DT, scheme=scheme).trajectory
    fmu = cosimulate(sysf, x0f, t_end=T, dt=DT, scheme=scheme).trajectory
    assert _max_diff(native, fmu) < 1e-12
    item = fmu.meta["equipment"][0]
    assert item["type"] == "fmu" and item["jacobian"] == "directional derivatives" and item["input_derivatives"] == 3
    # the FMU reports its energy and dissipated work: the balance is checked, and agrees with the native run
    assert fmu.meta["energy"]["balance_checked"]
    assert fmu.meta["energy"]["max_abs_balance_error_J"] == pytest.approx(
        native.meta["energy"]["max_abs_balance_error_J"], rel=1e-6, abs=1e-12)


def test_finite_difference_jacobian_is_said_and_close(smd_fmu, tmp_path):
    case, path = smd_fmu
    plain = _variant(path, tmp_path / "plain.fmu", s=('providesDirectionalDerivatives="true"',
                                                      'providesDirectionalDerivatives="false"'))
    assert FmuEquipment("smd", "tip2", fmu=plain).parameters()["jacobian"] == "finite differences"  # auto
    sysf, x0f = _fmu_system(case, path, jacobian="finite-differences")
    native = cosimulate(case.system, case.x0, t_end=T, dt=DT, scheme="implicit").trajectory
    fmu = cosimulate(sysf, x0f, t_end=T, dt=DT, scheme="implicit").trajectory
    assert fmu.meta["equipment"][0]["jacobian"] == "finite differences"
    assert _max_diff(native, fmu) < 1e-7  # the wrench is affine in the accelerations: differences are near exact


def test_without_state_get_set_only_zoh_runs(smd_fmu, tmp_path):
    case, path = smd_fmu
    flat = _variant(path, tmp_path / "flat.fmu", s=('canGetAndSetFMUState="true"', 'canGetAndSetFMUState="false"'))
    sysf, x0f = _fmu_system(case, flat)
    with pytest.raises(FmuError, match="canGetAndSetFMUState is false"):
        cosimulate(sysf, x0f, t_end=T, dt=DT, scheme="implicit")
    native = cosimulate(case.system, case.x0, t_end=T, dt=DT, scheme="zoh").trajectory
    fmu = cosimulate(sysf, x0f, t_end=T, dt=DT, scheme="zoh").trajectory
    assert _max_diff(native, fmu) < 1e-12
    assert fmu.meta["equipment"][0]["can_get_set_state"] is False


def test_without_input_derivatives_the_inputs_are_held(built, tmp_path):
    """An FMI 2 FMU that cannot interpolate its inputs gets each step's starting kinematics, held: a different
    (lower-order) input than the scheme's cubic, so the run departs from the native one, slightly."""
    case, path = built[0], built[1][2]
    held = _variant(path, tmp_path / "held.fmu", s=('canInterpolateInputs="true"', 'canInterpolateInputs="false"'))
    sysf, x0f = _fmu_system(case, held)
    assert sysf.equipment[0].parameters()["input_derivatives"] == 0
    native = cosimulate(case.system, case.x0, t_end=T, dt=DT, scheme="implicit3-c1").trajectory
    diff = _max_diff(native, cosimulate(sysf, x0f, t_end=T, dt=DT, scheme="implicit3-c1").trajectory)
    assert 1e-9 < diff < 1e-2


def test_a_subset_mapping_and_renamed_variables(smd_fmu, tmp_path):
    """Outputs mapped by another name; the 6 angular inputs left out (planar: they stay zero here)."""
    case, path = smd_fmu
    renamed = _variant(path, tmp_path / "renamed.fmu", s=('name="f_W_x"', 'name="Fx"'))
    inputs = {k: k for k in ("p_WS_x", "p_WS_y", "p_WS_z", "R_WS_11", "R_WS_21", "R_WS_31", "R_WS_12", "R_WS_22",
                             "R_WS_32", "R_WS_13", "R_WS_23", "R_WS_33", "v_WS_x", "v_WS_y", "v_WS_z", "w_WS_z",
                             "a_WS_x", "a_WS_y", "a_WS_z", "alpha_WS_z")}
    outputs = {"f_W_x": "Fx", "f_W_y": "f_W_y", "f_W_z": "f_W_z", "n_W_z": "n_W_z"}
    sysf, x0f = _fmu_system(case, renamed, inputs=inputs, outputs=outputs)
    assert sysf.equipment[0].parameters()["inputs"] == 20
    native = cosimulate(case.system, case.x0, t_end=T, dt=DT, scheme="implicit3-c1").trajectory
    assert _max_diff(native, cosimulate(sysf, x0f, t_end=T, dt=DT, scheme="implicit3-c1").trajectory) < 1e-12


@pytest.mark.parametrize("mapping, key", [
    ({"inputs": {"a_WS_x": "no_such_input"}}, "fmu.inputs.a_WS_x"),
    ({"inputs": {"acc_x": "a_WS_x"}}, "fmu.inputs.acc_x"),
    ({"outputs": {"f_W_x": "a_WS_x"}}, "fmu.outputs.f_W_x"),  # an input, not an output
    ({"energy": "f_W_q"}, "fmu.energy"),
])
def test_a_bad_mapping_is_one_error_naming_the_key(smd_fmu, mapping, key):
    case, path = smd_fmu
    with pytest.raises(FmuError) as err:
        FmuEquipment("smd", "tip2", fmu=path, **mapping)
    assert key in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


def test_not_an_fmu_and_monolithic_refusal(smd_fmu, tmp_path):
    case, path = smd_fmu
    (tmp_path / "junk.fmu").write_text("not a zip")
    with pytest.raises(FmuError, match="not a readable FMU"):
        FmuEquipment("smd", "tip2", fmu=tmp_path / "junk.fmu")
    with pytest.raises(FmuError, match="no FMU file"):
        FmuEquipment("smd", "tip2", fmu=tmp_path / "absent.fmu")
    sysf, x0f = _fmu_system(case, path)
    with pytest.raises(UnsupportedEquipmentError, match="only in co-simulation"):
        simulate(sysf, x0f, t_end=T, dt=DT)


def test_scenario_declares_an_fmu_item(smd_fmu, tmp_path):
    from equipoise.scenario import load_scenario

    case, path = smd_fmu
    shutil.copy(path, tmp_path / "item.fmu")
    text = """model:
  planar_chain: {masses: [1.2, 0.9], lengths: [1.2, 0.8]}
equipment:
  - {type: fmu, name: smd, site: tip2, file: item.fmu, outputs: {f_W_x: f_W_x, f_W_y: f_W_y}}
horizon: {t_end: 0.1}
"""
    (tmp_path / "s.yaml").write_text(text)
    sc = load_scenario(tmp_path / "s.yaml")
    assert sc.system.equipment[0].parameters()["outputs"] == 2
    (tmp_path / "bad.yaml").write_text(text.replace("f_W_y: f_W_y", "f_W_y: force_y"))
    with pytest.raises(FmuError) as err:
        load_scenario(tmp_path / "bad.yaml")
    assert "bad.yaml" in str(err.value) and "equipment[0].outputs.f_W_y" in str(err.value)


def test_cli_export_fmu_then_cosim_refuses_monolithic(tmp_path):
    from typer.testing import CliRunner

    from equipoise.cli.app import app
    from fmpy.validation import validate_fmu

    runner = CliRunner()
    out = tmp_path / "smd.fmu"
    res = runner.invoke(app, ["export-fmu", "one-link-smd", "--out", str(out), "--substeps", "2", "--fmi-version", "2"])
    assert res.exit_code == 0, res.output
    assert validate_fmu(str(out)) == []
    res = runner.invoke(app, ["export-fmu", "one-link-smd", "--item", "nope", "--out", str(out)])
    assert res.exit_code == 2 and "--item nope" in res.output
    (tmp_path / "s.yaml").write_text("model:\n  planar_chain: {masses: [1.0], lengths: [1.0]}\nequipment:\n"
                                     "  - {type: fmu, name: smd, site: tip1, file: smd.fmu}\nhorizon: {t_end: 0.1}\n")
    res = runner.invoke(app, ["simulate", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "run")])
    assert res.exit_code == 2 and "only in co-simulation" in res.output


def test_start_values_set_the_exported_initial_state(smd_fmu):
    case, path = smd_fmu
    sysf, x0f = _fmu_system(case, path, start={"q0.smd.r": 0.01, "v0.smd.r": -0.2})
    x0 = np.array(case.x0, float)
    i = case.system.coordinate_names.index("smd.r")
    x0[i], x0[case.system.nq + i] = 0.01, -0.2
    native = cosimulate(case.system, x0, t_end=T, dt=DT, scheme="implicit3-c1").trajectory
    assert _max_diff(native, cosimulate(sysf, x0f, t_end=T, dt=DT, scheme="implicit3-c1").trajectory) < 1e-12
    with pytest.raises(FmuError, match=r"fmu\.start\.f_W_x: 'f_W_x' is a Float64 output"):
        FmuEquipment("smd", "tip2", fmu=path, start={"f_W_x": 1.0})


def test_a_rigid_payload_fmu_beside_a_native_item(tmp_path):
    """The scenario's camera (a rigid payload: no coordinates, all feedthrough) exported from the scenario's start,
    coupled as an FMU beside the native spring-mass-damper: equal to the all-native run."""
    from pathlib import Path

    from equipoise.scenario import load_scenario

    sc = load_scenario(Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "four_link_two_items.yaml")
    s = sc.system
    camera = next(e for e in s.equipment if e.name == "camera")
    path = export_fmu(s, "camera", tmp_path / "camera.fmu", x0=sc.x0)
    items = [FmuEquipment("camera", camera.site, fmu=path) if e.name == "camera" else e for e in s.equipment]
    mixed = assemble(s.primary, items)
    x0 = np.r_[sc.x0[:mixed.nq], sc.x0[s.nq:s.nq + mixed.nq]]  # the camera has no coordinates: the rest align
    native = cosimulate(s, sc.x0, t_end=T, dt=DT, scheme="implicit3-c1").trajectory
    fmu = cosimulate(mixed, x0, t_end=T, dt=DT, scheme="implicit3-c1").trajectory
    keys = [k for k in fmu.columns if k in native.columns and not k.endswith("_ddot")]
    assert len(keys) > 20
    assert max(float(np.max(np.abs(native[k] - fmu[k]))) for k in keys) < 1e-12
    from equipoise.errors import InputError
    from equipoise.export.osim import to_osim

    with pytest.raises(InputError, match="FMU item has no bodies"):  # never written without it, silently
        to_osim(mixed)


def test_an_fmu_failing_mid_run_raises_its_own_error(smd_fmu, monkeypatch):
    """An error inside the FMU's callbacks (CasADi would make it a bare RuntimeError) reaches the caller as itself."""
    from equipoise.errors import RunError
    from equipoise.fmi.unit import FmuUnit

    case, path = smd_fmu
    sysf, x0f = _fmu_system(case, path)
    step, calls = FmuUnit.step, []

    def failing(self, *args):
        calls.append(1)
        if len(calls) == 50:
            raise RunError("the FMU gave up")
        return step(self, *args)

    monkeypatch.setattr(FmuUnit, "step", failing)
    with pytest.raises(RunError, match="the FMU gave up"):
        cosimulate(sysf, x0f, t_end=T, dt=DT, scheme="implicit3-c1")


def test_a_diverging_run_without_state_get_set_is_diagnosed(smd_fmu, tmp_path):
    from equipoise.errors import CouplingDivergedError

    case, path = smd_fmu
    flat = _variant(path, tmp_path / "flat.fmu", s=('canGetAndSetFMUState="true"', 'canGetAndSetFMUState="false"'))
    sysf, x0f = _fmu_system(case, flat)
    with pytest.raises(CouplingDivergedError, match="diverged at macro step"):
        cosimulate(sysf, x0f, t_end=1.0, dt=0.1, scheme="zoh")


def test_export_refuses_a_folder_as_its_target(tmp_path):
    from equipoise.cases import get_case
    from equipoise.errors import InputError

    with pytest.raises(InputError, match="is a folder"):
        export_fmu(get_case("two-link-smd").system, "smd", tmp_path)
    assert list(tmp_path.iterdir()) == []
