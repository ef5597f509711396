"""Stage 3 of loading a scenario: values and references, across the items that passed the schema.

:func:`check_document` re-validates each item of the raw document on its own,
so that one malformed item does not hide the problems of the others, and
returns every problem as ``(key path, message)``.  It assembles the primary
model's parts as a *draft* (plain :class:`Body`/:class:`Joint`/:class:`Site`
records, no :class:`Model`) and runs :func:`check_model` on it, mapping that
function's key paths (``joints[2].R_PJ``) back to the document's
(``model.joints[3].origin.rotation``).  Problems that could only follow from
an item already reported (a joint whose child body failed the schema) are
not reported a second time.
"""

from __future__ import annotations

import re
import heapq
from dataclasses import dataclass, field, replace
from types import SimpleNamespace
from typing import Callable

import numpy as np
from pydantic import TypeAdapter, ValidationError

from equipoise.model.builders import planar_chain_parts
from equipoise.results.names import name_problems
from equipoise.model.description import GRAVITY_Y_DOWN, Body, Inertial, Joint, JointSpring, Site, check_model
from equipoise.scenario.magnitudes import magnitude_problems
from equipoise.scenario.schema import (CONFIG, EQUIPMENT_TYPES, BodySpec, HorizonSpec, HumanSpec, InitialSpec,
                                       JointSpec, PlanarChainSpec, SiteSpec, Spec, Vec3, number_literal)

Problems = list[tuple[tuple, str]]
WORLD = "world"
_VEC3 = TypeAdapter(Vec3, config=CONFIG)
_PLACEHOLDERS = (1.0, "_", (), False, {})


@dataclass(frozen=True)
class Plan:
    """What stage 3 hands to the builder: the primary parts in tree order and the initial values."""

    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    sites: tuple[Site, ...]
    q: dict[str, float]
    v: dict[str, float]
    gravity: tuple | None = None  # a human's or a model file's own, unless the scenario gives gravity


@dataclass
class _Draft:
    bodies: list[Body] = field(default_factory=list)
    joints: list[Joint] = field(default_factory=list)
    sites: list[Site] = field(default_factory=list)
    where: dict[tuple[str, int], Callable[[list[str]], tuple]] = field(default_factory=dict)
    body_names: set[str] = field(default_factory=set)   # every name given, valid or not
    site_names: set[str] = field(default_factory=set)   # every name given, valid or not
    coords: list[str] | None = None                      # None: not known (an item failed)
    sites_known: bool = True                             # every site item could be read
    complete: bool = True
    gravity: tuple | None = None                         # a model file's own gravity


def _try(schema, value):
    try:
        if isinstance(schema, TypeAdapter):
            return schema.validate_python(value)
        return schema.model_validate(value)
    except ValidationError:
        return None


def _items(container: dict, key: str) -> tuple[list, bool]:
    """The raw list under ``key`` and whether it is a list (or absent)."""
    v = container.get(key)
    return (v, True) if isinstance(v, list) else ([], v is None)


def equipment_kind(item):
    """An item's ``type`` if it is a known equipment type, else ``None`` (a list or map is no type)."""
    kind = item.get("type") if isinstance(item, dict) else None
    return kind if isinstance(kind, str) and kind in EQUIPMENT_TYPES else None


def _raw_name(item, key: str = "name"):
    return item.get(key) if isinstance(item, dict) and isinstance(item.get(key), str) else None


def _extend(p: Problems, prefix: tuple, found) -> None:
    p.extend((prefix + tuple(k), m) for k, m in found)


def _listing(names) -> str:
    return ", ".join(names) if names else "none"


def salvage(cls: type[Spec], raw) -> Spec | None:
    """``raw`` validated as ``cls``, with every field that fails the schema set to ``None``.

    So that the values of the other fields are checked beside the schema's errors.
    ``None`` when ``raw`` is not a mapping.
    """
    if not isinstance(raw, dict):
        return None
    try:
        return cls.model_validate(raw)
    except ValidationError as exc:
        bad = {e["loc"][0] for e in exc.errors() if e["loc"]}
    data = {k: v for k, v in raw.items() if k in cls.model_fields and k not in bad}
    for key in sorted(k for k in bad if k in cls.model_fields and cls.model_fields[k].is_required()):
        for guess in _PLACEHOLDERS:  # any value the schema accepts: it is replaced by None below
            try:
                cls.model_validate({**data, key: guess})
            except ValidationError as exc:
                if any(e["loc"][:1] == (key,) for e in exc.errors()):
                    continue
            data[key] = guess
            break
        else:
            return None
    try:
        spec = cls.model_validate(data)
    except ValidationError:
        return None
    return spec.model_copy(update={k: None for k in bad if k in cls.model_fields})


def _value_problems(raw: dict, p: Problems) -> None:
    """Each item's own ``problems()``, whether or not some of its fields failed the schema."""
    def one(cls, item, prefix):
        spec = salvage(cls, item) if cls is not None else None
        if spec is not None:
            _extend(p, prefix, spec.problems())

    m = raw.get("model")
    if isinstance(m, dict):
        if m.get("planar_chain") is not None:
            one(PlanarChainSpec, m["planar_chain"], ("model", "planar_chain"))
        for key, cls in (("bodies", BodySpec), ("joints", JointSpec), ("sites", SiteSpec)):
            for i, item in enumerate(_items(m, key)[0]):
                one(cls, item, ("model", key, i))
    for i, item in enumerate(_items(raw, "equipment")[0]):
        kind = equipment_kind(item)
        one(EQUIPMENT_TYPES[kind] if kind else None, item, ("equipment", i))
    one(HorizonSpec, raw.get("horizon"), ("horizon",))


def check_document(raw: dict) -> tuple[Plan | None, Problems]:
    """Every value and reference problem of the raw document; a :class:`Plan` when there are none.

    Implausible magnitudes (:func:`magnitude_problems`) come first; the other
    checks compute with the values (squares of lengths), and an overflow there
    follows from a magnitude already reported.
    """
    p: Problems = magnitude_problems(raw)
    try:
        return _check_values(raw, p)
    except ArithmeticError as exc:
        return None, p or [((), f"numbers out of range ({exc})")]


def _check_values(raw: dict, p: Problems) -> tuple[Plan | None, Problems]:
    _value_problems(raw, p)
    m = raw.get("model")
    draft = _check_model(m, p) if isinstance(m, dict) else None
    specs, failed = _check_equipment(raw.get("equipment"), draft, p)
    q, v = _check_initial(raw.get("initial_state"), draft, specs, failed, p)
    if draft is not None and draft.coords is not None:  # the result columns these names make
        where = ("model", "planar_chain", "joint_names") if isinstance(m.get("planar_chain"), dict) \
            else ("model", "joints")
        coords = draft.coords + [f"{e.name}.{c}" for _, e in specs for c in e.coordinates()]
        p += [(where, msg) for msg in name_problems(model=None, coordinates=coords,
                                                    items=[e.name for _, e in specs], torques=draft.coords)]
    plan = None
    if draft is not None and draft.complete and not p:
        plan = Plan(tuple(draft.bodies), tuple(draft.joints), tuple(draft.sites), q, v, draft.gravity)
    return plan, p


# --- the primary model ---------------------------------------------------------------------------
def _check_model(m: dict, p: Problems) -> _Draft | None:
    has_tree = bool(m.get("bodies") or m.get("joints"))
    given = [k for k in ("human", "file", "planar_chain") if m.get(k) is not None] + (["bodies"] if has_tree else [])
    if len(given) > 1 and given[0] in ("human", "file"):
        p.append((("model",), f"give one of human, file, planar_chain, or bodies and joints, not {' and '.join(given)}"))
        return None
    if given and given[0] in ("human", "file"):
        return _external(m, p)
    if m.get("base") is not None or m.get("drop"):
        p.append((("model", "base" if m.get("base") is not None else "drop"), "applies to a model file only"))
    if m.get("planar_chain") is not None and has_tree:
        p.append((("model",), "give either planar_chain or bodies and joints, not both"))
        return None
    if m.get("planar_chain") is None and not has_tree:
        p.append((("model",), "needs a planar_chain, or bodies and joints"))
        return None
    draft = _planar(m["planar_chain"]) if m.get("planar_chain") is not None else _tree(m, p)
    if draft is None:
        return None
    _add_sites(m, draft, p)
    gravity = _try(_VEC3, m.get("gravity", GRAVITY_Y_DOWN))
    draft.complete &= gravity is not None
    reported = {loc for loc, _ in p}
    parts = SimpleNamespace(name="draft", bodies=tuple(draft.bodies), joints=tuple(draft.joints),
                            sites=tuple(draft.sites), gravity=np.array(gravity or GRAVITY_Y_DOWN, float))
    for text in check_model(parts):  # the built-in model checks, on the draft
        key, msg = text.split(": ", 1)
        loc = _locate(draft, key)
        if loc is not None and loc not in reported:
            p.append((loc, msg))
    return draft


def _external(m: dict, p: Problems) -> _Draft | None:
    """A ``human`` or a URDF/MJCF ``file`` (the loader made its path absolute): built whole, sites added."""
    from equipoise.model.human import human
    from equipoise.scenario.importer import load_model

    key = "human" if m.get("human") is not None else "file"
    ss = [_try(SiteSpec, s) for s in _items(m, "sites")[0]]
    if None in ss or not _items(m, "sites")[1]:
        return None  # the schema reports the site
    extra = {s.name: (s.body, s.pos, s.R()) for s in ss}
    try:
        if key == "file":
            if not isinstance(m["file"], str):
                return None
            model = load_model(m["file"], base=m.get("base"), drop=tuple(m.get("drop") or ()), sites=extra)
        else:
            spec = _try(HumanSpec, m["human"])
            if spec is None:
                return None
            model = human(**spec.model_dump())
            named = {b.name for b in model.bodies}
            for name, (body, pos, R) in extra.items():
                if body not in named:
                    p.append((("model", "sites"), f"no body '{body}'; the bodies are {_listing(sorted(named))}"))
                    return None
            model = replace(model, sites=model.sites + tuple(Site(n, b, pos, R) for n, (b, pos, R) in extra.items()))
    except (ValueError, KeyError) as exc:  # InputError is a ValueError
        p.append((("model", key), str(exc.args[0]) if isinstance(exc, KeyError) else str(exc)))
        return None
    d = _Draft(list(model.bodies), list(model.joints), list(model.sites), body_names={b.name for b in model.bodies},
               coords=list(model.coordinate_names))
    d.site_names = {s.name for s in model.sites}
    # gravity: the file's or the builder's, unless the scenario gives its own
    d.gravity = tuple(model.gravity) if "gravity" not in m else None
    return d


def _locate(draft: _Draft, key: str) -> tuple | None:
    """A :func:`check_model` key path → the document's key path (``None``: a stand-in's, dropped)."""
    hit = re.fullmatch(r"(bodies|joints|sites)\[(\d+)\]\.?(.*)", key)
    if hit and (hit[1], int(hit[2])) in draft.where:
        return draft.where[(hit[1], int(hit[2]))](hit[3].split(".") if hit[3] else [])
    return ("model", key) if key == "gravity" else ("model",)


def _renamed(base: tuple, renames: dict[str, tuple]) -> Callable[[list[str]], tuple]:
    return lambda fields: base + (renames.get(fields[0], (fields[0],)) + tuple(fields[1:]) if fields else ())


def _planar(raw) -> _Draft | None:
    base = ("model", "planar_chain")
    pc = _try(PlanarChainSpec, raw)
    if pc is None:
        return None
    if not pc.counts_ok():
        return None
    jn, bn = pc.names()
    lower, upper = pc.limits.bounds() if pc.limits else (-np.inf, np.inf)
    bodies, joints, sites = planar_chain_parts(pc.lengths, pc.masses, joint_names=jn, body_names=bn,
                                               point_mass=pc.point_mass, lower=lower, upper=upper,
                                               damping=pc.damping)
    d = _Draft(list(bodies), list(joints), list(sites), body_names=set(bn), coords=list(jn))
    for k in range(pc.n):
        d.where[("bodies", k)] = lambda f, k=k: base + {  # a rod's inertia follows its mass's sign
            "mass": ("masses", k), "inertia": ("masses", k), "name": ("body_names", k)}.get(f[0] if f else "",
                                                                                             ("lengths", k))
        d.where[("joints", k)] = lambda f, k=k: base + {"name": ("joint_names", k), "spring": ("damping", k),
                                                        "limits": ("limits",)}.get(f[0] if f else "", ())
        d.where[("sites", k)] = lambda f: base
    d.site_names = {s.name for s in sites}
    return d


def _tree(m: dict, p: Problems) -> _Draft:
    braw, bok = _items(m, "bodies")
    jraw, jok = _items(m, "joints")
    bs = [_try(BodySpec, b) for b in braw]
    js = [_try(JointSpec, j) for j in jraw]
    complete = bok and jok and None not in bs and None not in js
    d = _Draft(body_names={n for n in map(_raw_name, braw) if n})
    first = _unique_bodies(bs, p)
    hang, kids = _links(js, d.body_names, p)
    order = _tree_order(js, first, kids)
    if complete:
        on_tree = {js[ji].child for _, ji in order}
        for name, i in first.items():
            chain = _loop(name, hang, js)
            if name not in hang:
                p.append((("model", "bodies", i), f"body '{name}' has no joint (add a joint with child: {name})"))
            elif name not in on_tree and chain:
                p.append((("model", "joints", hang[name], "parent"),
                          f"body '{name}' does not hang from {WORLD}: its parents loop ({' -> '.join(chain)})"))
    # Joints off the tree (their parent missing, their child taken) are checked as roots, with a
    # stand-in body where theirs is missing: their axis, origin and spring get check_model's checks too.
    used = {ji for _, ji in order}
    extra = [(first[j.child] if hang.get(j.child) == ji and j.child in first else None, ji)
             for ji, j in enumerate(js) if j is not None and ji not in used]
    for k, (bi, ji) in enumerate(order + extra):
        j = _joint(js[ji])
        if k >= len(order):
            j = replace(j, parent=None, child=bs[bi].name if bi is not None else f"\0{ji}")
        if bi is None:
            d.bodies.append(Body(j.child, Inertial(1.0)))
            d.where[("bodies", k)] = lambda f: None
        else:
            b = bs[bi]
            d.bodies.append(Body(b.name, Inertial(b.mass, b.com, np.array(b.inertia, float))))
            d.where[("bodies", k)] = _renamed(("model", "bodies", bi), {})
        d.joints.append(j)
        d.where[("joints", k)] = _renamed(("model", "joints", ji), {
            "p_PJ": ("origin", "xyz"), "R_PJ": ("origin", js[ji].origin.rotation_key), "kind": ("type",)})
    d.complete = complete and len(order) == len(bs) and not extra
    d.coords = [j.name for j in d.joints if j.nq] if d.complete else None
    return d


def _unique_bodies(bs: list, p: Problems) -> dict[str, int]:
    """Index of each valid body by name (the first, when a name is given twice)."""
    first: dict[str, int] = {}
    for i, b in enumerate(bs):
        if b is None:
            continue
        if b.name == WORLD:
            p.append((("model", "bodies", i, "name"), f"'{WORLD}' is reserved for the base"))
        elif b.name in first:
            p.append((("model", "bodies", i, "name"),
                      f"duplicate body name '{b.name}' (also model.bodies[{first[b.name]}])"))
        else:
            first[b.name] = i
    return first


def _links(js: list, body_names: set[str], p: Problems) -> tuple[dict[str, int], dict[str, list[int]]]:
    """``(joint of each child body, joints under each parent)``, checking the references."""
    hang: dict[str, int] = {}
    kids: dict[str, list[int]] = {}
    known = f"; the bodies are {_listing(sorted(body_names))}"
    for i, j in enumerate(js):
        if j is None:
            continue
        key = ("model", "joints", i)
        if j.child not in body_names:
            p.append((key + ("child",), f"no body '{j.child}'{known}"))
        if j.parent != WORLD and j.parent not in body_names:
            p.append((key + ("parent",), f"no body '{j.parent}' (use '{WORLD}' for the base){known}"))
        if j.parent == j.child:
            p.append((key + ("parent",), f"joint '{j.name}' connects body '{j.child}' to itself"))
        elif j.child in hang:
            p.append((key + ("child",), f"body '{j.child}' already hangs from joint '{js[hang[j.child]].name}' "
                                        f"(model.joints[{hang[j.child]}])"))
        else:
            hang[j.child] = i
            kids.setdefault(j.parent, []).append(i)
    return hang, kids


def _tree_order(js: list, first: dict[str, int], kids: dict[str, list[int]]) -> list[tuple[int, int]]:
    """``(body index, joint index)`` from the base: parents before children, otherwise in document
    order (so a document written parents-first keeps its order, and check_model's positions are the
    document's).  Each body hangs from one joint, so each is reached once."""
    order, ready = [], list(kids.get(WORLD, []))
    heapq.heapify(ready)
    while ready:
        ji = heapq.heappop(ready)
        if js[ji].child in first:
            order.append((first[js[ji].child], ji))
            for k in kids.get(js[ji].child, []):
                heapq.heappush(ready, k)
    return order


def _loop(name: str, hang: dict, js) -> list[str]:
    """The chain of parents from ``name`` if it runs into a loop, else []."""
    chain, x = [], name
    while x in hang and x not in chain:
        chain.append(x)
        x = js[hang[x]].parent
    return chain + [x] if x in chain else []


def _joint(j: JointSpec) -> Joint:
    axis = np.array(j.axis, float)
    n = np.linalg.norm(axis)
    lower, upper = j.limits.bounds() if j.limits else (-np.inf, np.inf)
    spring = JointSpring(j.spring.k, j.spring.c, j.spring.q0) if j.spring else None
    return Joint(j.name, j.type, None if j.parent == WORLD else j.parent, j.child,
                 axis=axis / n if n > 1e-12 else axis, p_PJ=j.origin.xyz, R_PJ=j.origin.R(),
                 lower=lower, upper=upper, effort_limit=np.inf if j.effort_limit is None else j.effort_limit,
                 spring=spring)


def _add_sites(m: dict, d: _Draft, p: Problems) -> None:
    sraw, sok = _items(m, "sites")
    ss = [_try(SiteSpec, s) for s in sraw]
    d.site_names |= {n for n in map(_raw_name, sraw) if n}
    d.sites_known = sok
    d.complete &= sok and None not in ss
    placed = {b.name for b in d.bodies}
    for i, s in enumerate(ss):
        if s is None:
            continue
        if s.body not in d.body_names:
            p.append((("model", "sites", i, "body"), f"no body '{s.body}'; the bodies are "
                                                     f"{_listing(sorted(d.body_names))}"))
        elif s.body in placed:
            d.where[("sites", len(d.sites))] = _renamed(("model", "sites", i),
                                                        {"p_BS": ("pos",), "R_BS": (s.rotation_key,)})
            d.sites.append(Site(s.name, s.body, s.pos, s.R()))


# --- equipment and the initial state -------------------------------------------------------------
def _check_equipment(raw, d: _Draft | None, p: Problems) -> tuple[list, set[str]]:
    """``(items with their index, names of the items whose coordinates are unknown)``.

    An item that fails the schema is still checked, its bad fields ``None`` (:func:`salvage`).
    """
    items = raw if isinstance(raw, list) else []
    specs, failed, first = [], set(), {}
    sites = {s.name: s.body for s in d.sites} if d is not None else {}
    for i, item in enumerate(items):
        kind = equipment_kind(item)
        e = salvage(EQUIPMENT_TYPES[kind], item) if kind else None
        name = _raw_name(item)
        if name is not None:
            if name in first:
                p.append((("equipment", i, "name"), f"duplicate equipment name '{name}' (also equipment[{first[name]}])"))
            first.setdefault(name, i)
        if e is None or e.name is None or e.coordinates() is None:
            failed |= {name} if name else set()
        else:
            specs.append((i, e))
        if e is not None and e.site is not None and d is not None and d.sites_known and \
                e.site not in sites and e.site not in d.site_names:
            p.append((("equipment", i, "site"), _no_site(e.site, sites)))
    return specs, failed


def _no_site(name: str, sites: dict[str, str]) -> str:
    on = [s for s, b in sites.items() if b == name]
    if on:
        return f"'{name}' is a body, not a site; its sites are {_listing(on)}"
    if not sites:
        return f"no site '{name}': the model has no sites (add one under model.sites)"
    return f"no site '{name}'; the sites are " + ", ".join(f"{s} (on {b})" for s, b in sites.items())


def _check_initial(raw, d: _Draft | None, specs, failed: set[str], p: Problems):
    q: dict[str, float] = {}
    v: dict[str, float] = {}
    mine = {e.name: (i, e) for i, e in specs}
    for i, e in specs:  # per-item initial states, in the item's own coordinates
        for kind, target in (("q", q), ("v", v)):
            for c, val in (getattr(e.initial, kind) if e.initial else {}).items():
                if c not in e.coordinates():
                    have = f"its coordinates are {_listing(e.coordinates())}" if e.coordinates() \
                        else "it has no coordinates"
                    p.append((("equipment", i, "initial", kind, c), f"{e.type} '{e.name}' has no coordinate "
                                                                    f"'{c}'; {have}"))
                target[f"{e.name}.{c}"] = val
    init = _try(InitialSpec, raw) if isinstance(raw, dict) else None
    if init is None:
        return q, v
    coords = None if d is None or d.coords is None else \
        d.coords + [f"{e.name}.{c}" for _, e in specs for c in e.coordinates()]
    limits = {j.name: (j.lower, j.upper) for j in (d.joints if d else []) if j.nq}
    for kind, target in (("q", q), ("v", v)):
        for c, val in getattr(init, kind).items():
            key = ("initial_state", kind, c)
            owner = c.split(".", 1)[0] if "." in c else None
            if c in target and owner in mine:
                p.append((key, f"also given as equipment[{mine[owner][0]}].initial.{kind}.{c.split('.', 1)[1]}"))
            elif coords is not None and c not in coords and owner not in failed:
                p.append((key, f"no coordinate '{c}'; the coordinates are {_listing(coords)}"))
            elif kind == "q" and c in limits and not limits[c][0] <= val <= limits[c][1]:
                p.append((key, f"{val} is outside the joint limits [{limits[c][0]}, {limits[c][1]}]"))
            target[c] = val
    return q, v
