"""Export an item of equipment as an FMI 3 (or FMI 2) co-simulation FMU.

The FMU is built from CasADi-generated C of the item's subsystem Functions (the
:class:`~equipoise.system.subsystems.EquipmentSubsystem` ``ode`` and ``wrench`` that the
co-simulation loops compile) and a fixed-step integrator of its own: ``substeps`` steps of
an explicit Runge–Kutta tableau per communication step, exactly as the co-simulation master
steps a native item (:mod:`equipoise.coupling.interface`).  Within a step the input is the
Taylor polynomial set by the importer: the 24 kinematics values and their first
:data:`~.names.INPUT_DERIVATIVE_ORDERS` time derivatives (inputs ``der1_*``, ``der2_*``, ...,
declared with FMI 3's ``derivative`` attribute; FMI 2: ``fmi2SetRealInputDerivatives``; left at zero
they hold the input).  The FMU
gets, sets and serializes its state and gives the directional derivatives of its outputs
(wrench, energy) with respect to the kinematics.

Outputs: the 6 wrench values, ``energy`` (J: the item's kinetic, gravitational and spring
energy, absolute), ``dissipated_work`` (J since the start) and the item's state ``[q; v]``;
parameters: its initial state (``q0.*``, ``v0.*``, set before initialization).
"""

from __future__ import annotations

import os
import platform
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path

import casadi as ca
import numpy as np

from equipoise.codegen.cache import find_compiler
from equipoise.dynamics.records import KIN_SIZE, AttachmentKinematics
from equipoise.results.atomic import atomic_output
from equipoise.errors import InputError, RunError
from equipoise.fmi.description import model_description
from equipoise.fmi.glue import CORE, implemented, stubs
from equipoise.fmi.glue2 import FMI2
from equipoise.fmi.glue3 import FMI3
from equipoise.fmi.names import INPUT_DERIVATIVE_ORDERS
from equipoise.integrate.steppers import explicit_rk
from equipoise.integrate.tableau import ButcherTableau, resolve_tableau
from equipoise.system.assembly import System
from equipoise.system.subsystems import EquipmentSubsystem


def _identifier(name: str) -> str:
    out = "".join(ch if ch.isalnum() else "_" for ch in name)
    return out if out[:1].isalpha() else f"eqp_{out}"


def item_functions(system: System, item: str, *, method: str | ButcherTableau = "rk4", substeps: int = 1,
                   prefix: str = "item") -> tuple[ca.Function, ca.Function, ca.Function]:
    """``(step, out, jac)`` of item ``item`` as the FMU runs them (see :mod:`.glue3`)."""
    it = EquipmentSubsystem.of(system, item)
    tab, s, D = resolve_tableau(method), int(substeps), INPUT_DERIVATIVE_ORDERS
    nx = it.nx
    xa, u, h = ca.SX.sym("xa", nx + 1), ca.SX.sym("u", KIN_SIZE * (1 + D)), ca.SX.sym("h")
    coef = [u[KIN_SIZE * k:KIN_SIZE * (k + 1)] for k in range(D + 1)]

    def K_at(tau):  # the input's Taylor polynomial, tau the time since the step's start
        out, fact = coef[0], 1.0
        for k in range(1, D + 1):
            fact *= k
            out = out + coef[k] * (tau ** k / fact)
        return out

    def ode(y, tau):
        x = y[:nx]
        return ca.vertcat(it.ode(x, K_at(tau)), it.dissipation(x))

    y, hs = xa, h / s
    for j in range(s):  # the item's own sub-steps, as the co-simulation master unrolls them
        y = explicit_rk(lambda i, yi, j=j: ode(yi, (j + float(tab.c[i])) * hs), y, hs, tab)
    step = ca.Function(f"{prefix}_step", [xa, u, h], [y])
    K = u[:KIN_SIZE]
    energy = it.equipment.energy(xa[:nx], AttachmentKinematics.from_vector(K), gravity=it.gravity)
    yv = ca.vertcat(it.wrench(xa[:nx], K), energy)
    out = ca.Function(f"{prefix}_out", [xa, u], [yv])
    jac = ca.Function(f"{prefix}_jac", [xa, u], [ca.densify(ca.jacobian(yv, K))])
    return step, out, jac


def _headers_dir() -> Path:
    try:
        import fmpy
    except ImportError:
        raise InputError("exporting an FMU needs FMPy (for the FMI headers): pip install 'equipoise[fmi]'") from None
    return Path(fmpy.__file__).resolve().parent / "c-code"


def _platform(fmi_version: int) -> tuple[str, str]:
    """The ``binaries/`` folder name of this platform (FMI 3: ``x86_64-linux``; FMI 2: ``linux64``) and the suffix."""
    machine = {"AMD64": "x86_64", "arm64": "aarch64"}.get(platform.machine(), platform.machine())
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "windows"}[platform.system()]
    ext = {"linux": ".so", "darwin": ".dylib", "windows": ".dll"}[system]
    if fmi_version == 2:
        return {"windows": "win"}.get(system, system) + ("64" if "64" in machine else "32"), ext
    return f"{machine}-{system}", ext


def export_fmu(system: System, item: str, path, *, method: str | ButcherTableau = "rk4",
               substeps: int = 1, fmi_version: int = 3, x0=None) -> Path:
    """Write item ``item`` of ``system`` as an FMI 3 (or, ``fmi_version=2``, FMI 2) co-simulation FMU at
    ``path``; returns the path.

    ``method`` and ``substeps``: the FMU's own integrator per communication step (the co-simulation
    master's ``equipment=`` stepper, so that importing the FMU reproduces a native run).  ``x0``: an
    assembled state of ``system`` whose item part is the FMU's default initial state (its ``q0.*``,
    ``v0.*`` parameters); default the item's own initial state.
    """
    if fmi_version not in (2, 3):
        raise InputError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    if item not in {e.name for e in system.equipment}:
        raise InputError(f"no equipment '{item}'; the items are {', '.join(e.name for e in system.equipment)}")
    if int(substeps) != substeps or substeps < 1:
        raise InputError(f"substeps must be an integer >= 1, got {substeps}")
    if Path(path).is_dir():
        raise InputError(f"{path}: is a folder; give the FMU's file name (e.g. {Path(path) / (item + '.fmu')})")
    cc = find_compiler()
    if cc is None:
        raise RunError("exporting an FMU needs a C compiler (gcc or cc, or EQUIPOISE_CC)")
    headers = _headers_dir()
    ident = _identifier(item)
    token = "{" + str(uuid.uuid4()) + "}"
    tab = resolve_tableau(method)
    step, out, jac = item_functions(system, item, method=tab, substeps=int(substeps), prefix=ident)
    nx = EquipmentSubsystem.of(system, item).nx
    e = next(e for e in system.equipment if e.name == item)
    if x0 is None:
        xe = np.asarray(e.initial_state(), float)
    else:
        x0 = np.asarray(x0, float).reshape(-1)
        if x0.size != system.nx:
            raise InputError(f"x0 must have {system.nx} entries (an assembled state of the system), got {x0.size}")
        xe = np.asarray(system.split_state(x0)[2][[i.name for i in system.equipment].index(item)], float)
    x0 = np.r_[xe, 0.0]
    glue = ((CORE + (FMI3 if fmi_version == 3 else FMI2)).replace("@P@", ident).replace("@NX@", str(nx + 1))
            .replace("@NU@", str(step.size1_in(1))).replace("@NY@", str(out.size1_out(0))).replace("@TOKEN@", token)
            .replace("@X0@", ", ".join(repr(float(v)) for v in x0)))
    glue += stubs((headers / f"fmi{fmi_version}FunctionTypes.h").read_text(), implemented(glue), version=fmi_version)
    plat, ext = _platform(fmi_version)
    path = Path(path)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp, "fmu")
        src = root / "sources"
        src.mkdir(parents=True)
        cg = ca.CodeGenerator(f"{ident}_model.c", {"with_header": True, "casadi_real": "double"})
        for f in (step, out, jac):
            cg.add(f)
        cg.generate(str(src) + os.sep)
        (src / f"{ident}.c").write_text(f'#include "{ident}_model.h"\n' + glue)
        (root / "modelDescription.xml").write_text(model_description(
            item=item, ident=ident, token=token, coordinates=e.coordinate_names, x0=xe, fmi_version=fmi_version,
            description=f"{e.kind} '{item}' on site '{e.site}' under gravity {list(map(float, system.primary.gravity))} "
                        f"m/s2 ({tab.name}, {substeps} sub-steps per step)"))
        if fmi_version == 3:  # FMI 3's description of how to build the sources (FMI 2 has none)
            (src / "buildDescription.xml").write_text(
                '<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">\n'
                f'  <BuildConfiguration modelIdentifier="{ident}">\n    <SourceFileSet language="C99">\n'
                f'      <SourceFile name="{ident}_model.c"/>\n      <SourceFile name="{ident}.c"/>\n'
                '    </SourceFileSet>\n  </BuildConfiguration>\n</fmiBuildDescription>\n')
        binary = root / "binaries" / plat / f"{ident}{ext}"
        binary.parent.mkdir(parents=True)
        cmd = [cc.path, "-O2", "-fPIC", "-shared", "-fno-math-errno", "-fvisibility=default", f"-I{headers}",
               f"-I{src}", str(src / f"{ident}_model.c"), str(src / f"{ident}.c"), "-o", str(binary), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode:
            raise RunError(f"building the FMU of '{item}' failed: {done.stderr.strip()[:2000]}")
        with atomic_output(path) as partial:  # complete or absent, and two exports never share a temporary
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
                for f in sorted(root.rglob("*")):
                    if f.is_file():
                        z.write(f, f.relative_to(root).as_posix())
    return path
