"""The variants of a sweep: a grid, random draws, a Latin hypercube, or an explicit table; each keyed by a hash.

A variant's key hashes everything that decides its result (the base, the
mode and its options, the outputs, the parameter values and the equipoise
version), so a finished run file is found again by any later sweep that
asks the same question, and never mistaken for another.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from importlib import metadata

import numpy as np

from equipoise.errors import InputError
from equipoise.sweeps.spec import MAX_VARIANTS, SweepSpec


def variant_table(spec: SweepSpec) -> tuple[list[str], np.ndarray]:
    """Parameter names and a ``V × P`` table of their values, one row per variant."""
    names = list(spec.parameters)
    pars = [spec.parameters[n] for n in names]
    if spec.sampling == "grid":
        axes = [p.grid_values() for p in pars]
        total = int(np.prod([a.size for a in axes], dtype=float))
        if total > MAX_VARIANTS:
            raise InputError(f"the grid has {total:.3g} variants, more than {MAX_VARIANTS:.0e}")
        table = np.array(list(itertools.product(*axes)), float).reshape(total, len(names))
    elif spec.sampling == "table":
        table = np.column_stack([np.asarray(p.values, float) for p in pars])
    else:
        if spec.count > MAX_VARIANTS:
            raise InputError(f"count {spec.count} is more than {MAX_VARIANTS:.0e} variants")
        rng = np.random.default_rng(spec.seed)
        n, d = spec.count, len(names)
        if spec.sampling == "random":
            u = rng.random((n, d))
        else:  # Latin hypercube: one draw in each of n strata per parameter, strata shuffled independently
            u = (np.argsort(rng.random((n, d)), axis=0) + rng.random((n, d))) / n
        table = np.empty((n, d))
        for j, p in enumerate(pars):
            lo, hi = p.range
            table[:, j] = np.exp(np.log(lo) + u[:, j] * np.log(hi / lo)) if p.scale == "log" else lo + u[:, j] * (hi - lo)
    return names, table


def _version() -> str:
    try:
        return metadata.version("equipoise")
    except metadata.PackageNotFoundError:  # pragma: no cover - a source checkout without metadata
        return "unknown"


def question_key(spec: SweepSpec, base_fingerprint: str) -> dict:
    """What every variant of ``spec`` shares: the base (by content), the mode, its options, the outputs."""
    return {"base": base_fingerprint, "mode": spec.mode, "options": dict(sorted(spec.options.items())),
            "outputs": list(spec.outputs), "keep_trajectories": spec.keep_trajectories, "equipoise": _version()}


def variant_key(question: dict, values: dict[str, float]) -> str:
    """The hash that names a variant's run file (``runs/<key>.json``)."""
    doc = {**question, "parameters": {k: float(v) for k, v in sorted(values.items())}}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]
