"""Scenario files: a YAML document → a validated description → a :class:`~equipoise.System`.

A scenario names the primary model, the equipment on it, the initial state
and the horizon (see ``docs/scenario-files.md`` and :mod:`.schema`).

Loading runs in three stages, and every problem of every stage is gathered
into one :class:`~equipoise.model.InvalidModelError` (``problems`` holds one
``file:line: key.path: message`` string each):

1. YAML: plain types only (the safe loader), nesting and expanded size
   bounded (:mod:`.yamlread`: an alias bomb or deep nesting is one error);
   a syntax error stops here, with its line.  Line numbers and duplicate
   keys come from the node tree, each node walked once.
2. Form: the pydantic schema (types, unknown keys, finite numbers).
3. Values and references: each item's ``problems()``, names and references
   across items, the tree, the initial state, and
   :func:`~equipoise.model.description.check_model` on the draft parts.

Nothing is built (no :class:`~equipoise.model.Model`, no equipment, no
system) until all three stages pass.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, get_args

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from equipoise.system.assembly import System, assemble
from equipoise.equipment import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper
from equipoise.errors import FmuError
from equipoise.model.description import InvalidModelError, Model
from equipoise.scenario.checks import check_document, equipment_kind
from equipoise.scenario.schema import EQUIPMENT_TYPES, ScenarioDocument, field_names
from equipoise.scenario.yamlread import read_text, read_yaml, yaml_problem
from equipoise.results.names import name_rule_problem

_BUILD = {"spring-mass-damper": SpringMassDamper, "point-mass-spring": PointMassSpring,
          "pendulum": Pendulum, "rigid-payload": RigidPayload}


def _fmu_item(e, i: int, source: str | None):
    """An FMU item, its file relative to the scenario file, checked against its modelDescription now."""
    from equipoise.fmi.equipment import FmuEquipment

    params = e.parameters()
    path = Path(params.pop("fmu")).expanduser()
    if source is not None and not path.is_absolute():
        path = Path(source).parent / path
    return FmuEquipment(e.name, e.site, fmu=path, source=source, key=f"equipment[{i}]", **params)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A loaded scenario: the assembled ``system``, its initial state ``x0 = [q; v]`` and horizon."""

    name: str
    system: System
    x0: np.ndarray
    t_end: float
    dt: float | None
    document: ScenarioDocument
    source: str | None = None


def load_scenario(path: str | Path) -> Scenario:
    """Read, validate and build the scenario file at ``path``."""
    path = Path(path)
    return _from_text(read_text(path), source=str(path), default_name=path.stem)


def scenario_from_dict(doc: Mapping[str, Any], *, source: str | None = None) -> Scenario:
    """Validate and build a scenario from an already-parsed document (no line numbers)."""
    return _build(doc, source=source, lines={}, early=[], default_name="scenario")


# --- stage 1: YAML -------------------------------------------------------------------------------
def _from_text(text: str, *, source: str, default_name: str) -> Scenario:
    try:
        raw, root = read_yaml(text, source=source)
    except yaml.YAMLError as exc:
        raise InvalidModelError([yaml_problem(exc, source)], source=source) from None
    lines: dict[tuple, int] = {}
    early: list[tuple[tuple, str]] = []
    if root is not None:
        _walk(root, (), lines, early, set())  # one set for the whole walk: an alias's node is walked once
    return _build(raw, source=source, lines=lines, early=early, default_name=default_name)


def _walk(node, loc: tuple, lines: dict, dups: list, seen: set) -> None:
    """Line of every key path; duplicate keys (which ``safe_load`` would silently drop)."""
    if id(node) in seen:  # an alias of a node already walked (on another path): its lines are known
        return
    seen.add(id(node))
    lines.setdefault(loc, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        first: dict[str, int] = {}
        for k, v in node.value:
            key = _key(k.value) if isinstance(k, yaml.ScalarNode) else None
            if key is None:
                continue
            if key in first:
                dups.append((loc + (key,), f"duplicate key '{key}' (first on line {first[key]})"))
            first[key] = k.start_mark.line + 1
            lines[loc + (key,)] = k.start_mark.line + 1
            _walk(v, loc + (key,), lines, dups, seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, loc + (i,), lines, dups, seen)


def _key(text: str):
    return int(text) if re.fullmatch(r"\d+", text) else text


# --- problems: formatting ------------------------------------------------------------------------
def format_path(loc: tuple) -> str:
    """``('equipment', 1, 'site')`` → ``equipment[1].site``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif re.fullmatch(r"[A-Za-z_][A-Za-z0-9_-]*", str(part)):
            out += f".{part}" if out else str(part)
        else:
            out += f'["{part}"]'
    return out or "(document)"


_TYPES = {"float_type": "a number", "int_type": "an integer", "string_type": "a string",
          "bool_type": "true or false", "tuple_type": "a list", "list_type": "a list",
          "dict_type": "a mapping", "model_type": "a mapping", "model_attributes_type": "a mapping"}


def _describe(x) -> str:
    kinds = {bool: "a boolean", str: "a string", int: "an integer", float: "a number", list: "a list",
             dict: "a mapping", type(None): "nothing (null)"}
    text = repr(x) if len(repr(x)) < 60 else repr(x)[:57] + "..."
    kind = kinds.get(type(x), type(x).__name__)
    return kind if x is None else f"{kind} {text}"


def _keys_at(loc: tuple, raw) -> set[str]:
    """The keys the schema allows in the mapping at ``loc`` of the raw document."""
    found, node = [ScenarioDocument], raw
    for part in loc:
        ok = isinstance(node, dict) or (isinstance(node, list) and isinstance(part, int) and part < len(node))
        node = node[part] if ok and (isinstance(node, list) or part in node) else None
        if isinstance(part, int):
            continue
        f = found[0].model_fields.get(part) if len(found) == 1 else None
        found, stack = [], [f.annotation] if f else []
        while stack:  # the spec classes inside the field's type (through tuples, unions, Optional)
            a = stack.pop()
            if isinstance(a, type) and issubclass(a, BaseModel):
                found.append(a)
            else:
                stack.extend(get_args(a))
    if len(found) > 1:  # the equipment union: the item's type says which
        found = [EQUIPMENT_TYPES[equipment_kind(node)]] if equipment_kind(node) else []
    return set(found[0].model_fields) if len(found) == 1 else field_names()


_SYNONYMS = {"damping": "c", "stiffness": "k", "spring_constant": "k", "rest_length": "r0", "parent_body": "parent",
             "position": "pos", "types": "type", "kind": "type", "m": "mass", "T": "t_end", "duration": "t_end"}


def _pydantic_problem(err: dict, raw) -> tuple[tuple, str]:
    raw_loc = [p for p in err["loc"] if p != "[key]"]
    # pydantic adds the item's type after equipment[i] (the union's tag); a key of that name elsewhere stays
    loc = tuple(p for i, p in enumerate(raw_loc) if not (p in EQUIPMENT_TYPES and i >= 2 and
                                                         raw_loc[i - 2] == "equipment" and isinstance(raw_loc[i - 1], int)))
    t, x, ctx = err["type"], err.get("input"), err.get("ctx") or {}
    if t == "missing":
        msg = "missing required key"
    elif t == "extra_forbidden":
        allowed = _keys_at(loc[:-1], raw)
        near = [_SYNONYMS[loc[-1]]] if _SYNONYMS.get(loc[-1]) in allowed else \
            difflib.get_close_matches(str(loc[-1]), allowed, n=1, cutoff=0.6)
        msg = f"unknown key '{loc[-1]}'" + (f" (did you mean '{near[0]}'?)" if near else "")
    elif t == "finite_number":
        msg = f"non-finite number {x}"
    elif t in _TYPES:
        msg = f"expected {_TYPES[t]}, got {_describe(x)}"
    elif t == "union_tag_invalid":
        msg = f"unknown equipment type {ctx.get('tag')!r}; the types are {', '.join(EQUIPMENT_TYPES)}"
    elif t == "union_tag_not_found":
        msg = f"missing key 'type' (one of {', '.join(EQUIPMENT_TYPES)})"
    elif t == "literal_error":
        msg = f"expected {ctx.get('expected')}, got {_describe(x)}"
    elif t == "value_error":
        msg = str(ctx.get("error", err["msg"]))
    elif t == "string_too_short":
        msg = "must not be empty"
    elif t == "string_pattern_mismatch":
        msg = (f"names may not contain '.' (it separates an item from its coordinates), whitespace, '/', '=', "
               f"',', quotes or backslashes (result files cannot hold them), got {x!r}")
    else:
        msg = err["msg"]
    return loc, msg


def _line(lines: dict, loc: tuple) -> int | None:
    for n in range(len(loc), -1, -1):
        if loc[:n] in lines:
            return lines[loc[:n]]
    return None


def _raise(problems: list[tuple[tuple, str]], *, source: str | None, lines: dict) -> None:
    seen, rows = set(), []
    for loc, msg in problems:
        if (loc, msg) not in seen:
            seen.add((loc, msg))
            rows.append((_line(lines, loc) or 0, len(rows), loc, msg))
    out = []
    for line, _, loc, msg in sorted(rows):
        where = f"{source}:{line}: " if source and line else (f"{source}: " if source else "")
        out.append(f"{where}{format_path(loc)}: {msg}")
    raise InvalidModelError(out, source=source)


# --- stages 2 and 3 ------------------------------------------------------------------------------
def _build(raw, *, source: str | None, lines: dict, early: list, default_name: str) -> Scenario:
    problems = list(early)
    if not isinstance(raw, dict):
        _raise(problems + [((), f"expected a mapping with keys model, equipment, initial_state and horizon, "
                                 f"got {_describe(raw)}")], source=source, lines=lines)
    doc = None
    try:
        doc = ScenarioDocument.model_validate(raw)
    except ValidationError as exc:
        problems += [_pydantic_problem(e, raw) for e in exc.errors()]
    model = raw.get("model")
    if isinstance(model, dict) and isinstance(model.get("file"), str) and source is not None:
        # a model file's path is relative to the scenario file
        raw = {**raw, "model": {**model, "file": str(Path(source).parent / Path(model["file"]).expanduser())}}
    plan, more = check_document(raw)  # stage 3, on the items that pass stage 2
    problems += more
    if problems or doc is None or plan is None:
        _raise(problems or [((), "invalid scenario")], source=source, lines=lines)
    model_name = doc.model.name or doc.name or default_name
    if name_rule_problem(model_name):  # only the file's name can get here: the schema checked the others
        _raise([(("model",), f"the model takes its name from the file, and {name_rule_problem(model_name)}; "
                             f"give model.name")], source=source, lines=lines)
    try:
        primary = Model(model_name, plan.bodies, plan.joints, plan.sites,
                        gravity=np.array(doc.model.gravity if plan.gravity is None else plan.gravity, float))
        equipment = [_fmu_item(e, i, source) if e.type == "fmu" else _BUILD[e.type](e.name, e.site, **e.parameters())
                     for i, e in enumerate(doc.equipment)]
        system = assemble(primary, equipment)
    except FmuError:  # names the file and the key already
        raise
    except InvalidModelError as exc:  # not expected after stage 3: report, never hide
        _raise([((), f"building the model failed: {p}") for p in exc.problems], source=source, lines=lines)
    except (ValueError, ArithmeticError) as exc:
        _raise([((), f"building the model failed: {exc}")], source=source, lines=lines)
    x0 = np.zeros(system.nx)
    for i, c in enumerate(system.coordinate_names):
        x0[i] = plan.q.get(c, 0.0)
        x0[system.nq + i] = plan.v.get(c, 0.0)
    x0.setflags(write=False)
    return Scenario(doc.name or default_name, system, x0, float(doc.horizon.t_end),
                    None if doc.horizon.dt is None else float(doc.horizon.dt), doc, source)
