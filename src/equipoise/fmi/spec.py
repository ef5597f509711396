"""What an FMU offers as equipment: its mapping onto the boundary records, checked against its modelDescription.

:func:`fmu_spec` reads the FMU's ``modelDescription.xml`` (through FMPy) and checks, before any
work starts, that it is an FMI 3 or FMI 2 co-simulation FMU and that every mapped name is a Float64
variable of the right causality; a problem raises one :class:`~equipoise.errors.FmuError`
naming the file and the key.

A mapping is ``{record name: FMU variable name}``: ``inputs`` from the 24 kinematics names of
:data:`~.names.KIN_NAMES` (default: every one the FMU has as an input of that name), ``outputs``
from the 6 wrench names of :data:`~.names.WRENCH_NAMES` (default likewise; at least one), and
optional ``energy`` and ``dissipated_work`` outputs that make the run's energy balance checkable;
``start`` sets parameters (or inputs) by name before the FMU initializes (an exported item's initial
state is its parameters ``q0.*``, ``v0.*``).
Inputs declared with FMI 3's ``derivative`` attribute (derivative of a mapped input, chained
for higher orders) receive the time derivatives of the scheme's input polynomial at each step; an
FMI 2 FMU that can interpolate its inputs (``canInterpolateInputs``) receives them through
``fmi2SetRealInputDerivatives``.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

from equipoise.errors import FmuError
from equipoise.fmi.names import DISSIPATED_NAME, ENERGY_NAME, INPUT_DERIVATIVE_ORDERS, KIN_NAMES, WRENCH_NAMES


@dataclass(frozen=True, eq=False)
class FmuSpec:
    """A checked FMU and its mapping (value references in record order)."""

    path: Path
    description: object           # FMPy's ModelDescription
    fmi_version: int              # 3 or 2
    input_derivatives: int        # orders of input derivatives the FMU takes (0: inputs held over a step)
    input_index: tuple[int, ...]  # kinematics record index of each mapped input
    input_vrs: tuple[int, ...]
    derivative_vrs: tuple[tuple[int, ...], ...]  # FMI 3: per order 1.., the derivative inputs of the mapped inputs
    output_index: tuple[int, ...]  # wrench record index of each mapped output
    output_vrs: tuple[int, ...]
    energy_vr: int | None
    dissipated_vr: int | None
    can_get_set_state: bool
    directional_derivatives: bool
    mapping: dict
    start_values: tuple[tuple[int, float], ...] = ()  # (value reference, value) set before initialization

    @property
    def jacobian(self) -> str:
        """How the interface Jacobian (feedthrough) is obtained."""
        return "directional derivatives" if self.directional_derivatives else "finite differences"


def _fail(where: str, key: str, why: str):
    raise FmuError(f"{where}: {key}: {why}")


def fmu_spec(path, *, inputs: dict | None = None, outputs: dict | None = None, energy: str | None = None,
             dissipated_work: str | None = None, start: dict | None = None, source: str | None = None,
             key: str = "fmu") -> FmuSpec:
    """Check FMU ``path`` and the mapping (see the module docstring); ``source``/``key`` name where it was
    declared (a scenario file and its key) in error messages."""
    path = Path(path)
    where = source or str(path)
    if not path.is_file():
        _fail(where, key, f"no FMU file '{path}'")
    try:
        from fmpy import read_model_description
    except ImportError:
        _fail(where, key, "FMU equipment needs FMPy: pip install 'equipoise[fmi]'")
    try:
        md = read_model_description(str(path), validate=False)
        with zipfile.ZipFile(path) as z:
            root = ElementTree.fromstring(z.read("modelDescription.xml"))
    except Exception as exc:  # a corrupt archive or XML: one line naming the file
        _fail(where, key, f"'{path}' is not a readable FMU ({type(exc).__name__}: {exc})")
    version = {"3": 3, "2": 2}.get(str(md.fmiVersion)[:1])
    if version is None:
        _fail(where, key, f"'{path}' is an FMI {md.fmiVersion} FMU; FMU equipment takes FMI 3 or FMI 2 co-simulation "
                          "FMUs")
    if md.coSimulation is None:
        _fail(where, key, f"'{path}' has no co-simulation interface (model exchange only)")
    cs = root.find("CoSimulation")
    flag = "providesDirectionalDerivatives" if version == 3 else "providesDirectionalDerivative"
    directional = cs is not None and cs.get(flag) in ("true", "1")
    by_name = {v.name: v for v in md.modelVariables}

    def variable(name, causality, k):
        v = by_name.get(name)
        if v is None:
            _fail(where, k, f"no variable '{name}' in '{path.name}'")
        if v.causality != causality or v.type not in ("Float64", "Real"):
            _fail(where, k, f"'{name}' is a {v.type} {v.causality}; expected a Float64 {causality}")
        return v

    def mapping(given, names, causality, what):
        if given is None:
            return {n: n for n in names if n in by_name and by_name[n].causality == causality}
        if not isinstance(given, dict):
            _fail(where, f"{key}.{what}", "expected a mapping from record names to FMU variable names")
        for rec in given:
            if rec not in names:
                _fail(where, f"{key}.{what}.{rec}", f"not a record name; use {', '.join(names)}")
        return {r: str(n) for r, n in given.items()}

    ins = mapping(inputs, KIN_NAMES, "input", "inputs")
    outs = mapping(outputs, WRENCH_NAMES, "output", "outputs")
    if not outs:
        _fail(where, f"{key}.outputs", f"no wrench output mapped ('{path.name}' has none named "
                                       f"{', '.join(WRENCH_NAMES)})")
    in_vars = {r: variable(n, "input", f"{key}.inputs.{r}") for r, n in ins.items()}
    out_vars = {r: variable(n, "output", f"{key}.outputs.{r}") for r, n in outs.items()}
    extra = {}
    for what, name, default in (("energy", energy, ENERGY_NAME), ("dissipated_work", dissipated_work,
                                                                  DISSIPATED_NAME)):
        if name is None and default in by_name and by_name[default].causality == "output":
            name = default
        extra[what] = variable(name, "output", f"{key}.{what}").valueReference if name is not None else None
    # input derivatives: FMI 3, inputs whose `derivative` is a mapped input (order 1), or such a derivative
    # (order 2, ...); FMI 2, through fmi2SetRealInputDerivatives where the FMU can interpolate its inputs
    derivs, level = [], {id(v): v for v in in_vars.values()}
    for _ in range(INPUT_DERIVATIVE_ORDERS if version == 3 and in_vars else 0):
        nxt = {id(v.derivative): v for v in md.modelVariables
               if v.causality == "input" and v.derivative is not None and id(v.derivative) in level}
        if len(nxt) != len(level):
            break
        ordered = [nxt[id(p)] for p in level.values()]
        derivs.append(tuple(v.valueReference for v in ordered))
        level = {id(v): v for v in ordered}
    starts = []
    for name, value in (start or {}).items():
        v = by_name.get(name)
        if v is None:
            _fail(where, f"{key}.start.{name}", f"no variable '{name}' in '{path.name}'")
        if v.causality not in ("parameter", "input") or v.type not in ("Float64", "Real"):
            _fail(where, f"{key}.start.{name}", f"'{name}' is a {v.type} {v.causality}; a start value sets a Float64 "
                                                "parameter or input")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value or abs(value) == float("inf"):
            _fail(where, f"{key}.start.{name}", f"expected a finite number, got {value!r}")
        starts.append((v.valueReference, float(value)))
    order = [KIN_NAMES.index(r) for r in in_vars]
    n_derivs = len(derivs) if version == 3 else \
        INPUT_DERIVATIVE_ORDERS if (in_vars and md.coSimulation.canInterpolateInputs) else 0
    return FmuSpec(path=path.resolve(), description=md, fmi_version=version, input_derivatives=n_derivs,
                   input_index=tuple(order),
                   input_vrs=tuple(v.valueReference for v in in_vars.values()), derivative_vrs=tuple(derivs),
                   output_index=tuple(WRENCH_NAMES.index(r) for r in out_vars),
                   output_vrs=tuple(v.valueReference for v in out_vars.values()),
                   energy_vr=extra["energy"], dissipated_vr=extra["dissipated_work"],
                   can_get_set_state=bool(md.coSimulation.canGetAndSetFMUstate),
                   directional_derivatives=directional, start_values=tuple(starts),
                   mapping={"inputs": ins, "outputs": outs, "energy": energy, "dissipated_work": dissipated_work})
