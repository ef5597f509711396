"""The ``modelDescription.xml`` of an exported item, FMI 3 or FMI 2 (the value references the glue serves).

Value references: 0 time; 1–24 the kinematics inputs; 25–96 their derivatives (FMI 3 variables
``der<k>_*`` with the ``derivative`` attribute; FMI 2 takes them through
``fmi2SetRealInputDerivatives`` instead); then the wrench (6), ``energy``, ``dissipated_work`` and
the item's state; then its initial state, parameters ``q0.<item>.<joint>``, ``v0.<item>.<joint>``.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from equipoise.dynamics.records import KIN_SIZE
from equipoise.fmi.names import (DISSIPATED_NAME, ENERGY_NAME, INPUT_DERIVATIVE_ORDERS, KIN_NAMES, KIN_UNITS,
                                 WRENCH_NAMES, WRENCH_UNITS, derivative_name)

_BASE = {"m": 'm="1"', "m/s": 'm="1" s="-1"', "rad/s": 'rad="1" s="-1"', "m/s2": 'm="1" s="-2"',
         "rad/s2": 'rad="1" s="-2"', "N": 'kg="1" m="1" s="-2"', "N.m": 'kg="1" m="2" s="-2"',
         "J": 'kg="1" m="2" s="-2"'}
_UNITS = ("  <UnitDefinitions>\n" + "\n".join(f'    <Unit name="{u}"><BaseUnit {b}/></Unit>' for u, b in _BASE.items())
          + "\n  </UnitDefinitions>")


@dataclass(frozen=True)
class _Var:
    name: str
    vr: int
    causality: str
    desc: str
    unit: str | None = None
    start: float | None = None
    derivative_of: int | None = None  # FMI 3 only


def _variables(coordinates, x0, *, fmi_version: int) -> list[_Var]:
    out = [_Var("time", 0, "independent", "time")]
    for i, (name, unit) in enumerate(zip(KIN_NAMES, KIN_UNITS)):
        start = 1.0 if name in ("R_WS_11", "R_WS_22", "R_WS_33") else 0.0
        out.append(_Var(name, 1 + i, "input", f"attachment kinematics: {name}", unit, start))
    vr = 1 + KIN_SIZE
    for order in range(1, INPUT_DERIVATIVE_ORDERS + 1):
        for name in KIN_NAMES:
            if fmi_version == 3:
                out.append(_Var(derivative_name(name, order), vr, "input",
                                f"time derivative {order} of {name} over a step", None, 0.0, vr - KIN_SIZE))
            vr += 1
    for name, unit in zip(WRENCH_NAMES, WRENCH_UNITS):
        out.append(_Var(name, vr, "output", f"wrench on the body at the site, world axes: {name}", unit))
        vr += 1
    out.append(_Var(ENERGY_NAME, vr, "output", "kinetic, gravitational and spring energy of the item", "J"))
    out.append(_Var(DISSIPATED_NAME, vr + 1, "output", "work dissipated in the item's dampers since the start", "J"))
    vr += 2
    state = [f"q.{c}" for c in coordinates] + [f"v.{c}" for c in coordinates]
    for k, name in enumerate(state):
        out.append(_Var(name, vr + k, "output", "the item's state"))
    vr += len(state)
    for k, name in enumerate(state):
        out.append(_Var(name.replace(".", "0.", 1), vr + k, "parameter", "the item's initial state", None,
                        float(x0[k])))
    return out


def _variability(v: _Var) -> str:
    return "fixed" if v.causality == "parameter" else "continuous"


def _attrs(v: _Var) -> str:
    return (f'name={quoteattr(v.name)} valueReference="{v.vr}" causality="{v.causality}" '
            f'variability="{_variability(v)}"')


def model_description(*, item: str, description: str, ident: str, token: str, coordinates, x0,
                      fmi_version: int = 3) -> str:
    """The XML text for an item with ``coordinates`` (its ``<item>.<joint>`` names) starting from ``x0``
    (``[q; v]``, the default of its ``q0.*``/``v0.*`` parameters)."""
    variables = _variables(coordinates, x0, fmi_version=fmi_version)
    outputs = [v for v in variables if v.causality == "output"]
    if fmi_version == 3:
        rows = []
        for v in variables:
            extra = (f' unit="{v.unit}"' if v.unit and v.unit != "1" else "") + \
                    (f' start="{v.start!r}"' if v.start is not None else "") + \
                    (f' derivative="{v.derivative_of}"' if v.derivative_of is not None else "")
            rows.append(f"    <Float64 {_attrs(v)}{extra} description={quoteattr(v.desc)}/>")
        structure = "\n".join([f'    <Output valueReference="{v.vr}"/>' for v in outputs]
                              + [f'    <InitialUnknown valueReference="{v.vr}"/>' for v in outputs])
        head = (f'<fmiModelDescription fmiVersion="3.0" modelName={quoteattr(item)} description={quoteattr(description)}\n'
                f'  generationTool="equipoise" instantiationToken="{token}">\n'
                f'  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="true"\n'
                '    canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="true"/>')
    else:
        rows = []
        for v in variables:
            real = (f' unit="{v.unit}"' if v.unit and v.unit != "1" else "") + \
                   (f' start="{v.start!r}"' if v.start is not None else "")
            rows.append(f"    <ScalarVariable {_attrs(v)} description={quoteattr(v.desc)}><Real{real}/></ScalarVariable>")
        index = {v.vr: i + 1 for i, v in enumerate(variables)}  # FMI 2 names outputs by 1-based position
        unknowns = "\n".join(f'      <Unknown index="{index[v.vr]}"/>' for v in outputs)
        structure = f"    <Outputs>\n{unknowns}\n    </Outputs>\n    <InitialUnknowns>\n{unknowns}\n    </InitialUnknowns>"
        head = (f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(item)} description={quoteattr(description)}\n'
                f'  guid="{token}" generationTool="equipoise" variableNamingConvention="flat" numberOfEventIndicators="0">\n'
                f'  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="true"\n'
                '    canInterpolateInputs="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true"\n'
                '    providesDirectionalDerivative="true"/>')
    return f"""<?xml version="1.0" encoding="UTF-8"?>
{head}
{_UNITS}
  <LogCategories>
    <Category name="logStatusError" description="errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
{structure}
  </ModelStructure>
</fmiModelDescription>
"""
