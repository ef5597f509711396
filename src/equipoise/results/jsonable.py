"""JSON for results: NumPy values and paths as plain JSON, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from equipoise.results.atomic import atomic_write_text


def json_default(o):
    """``json.dumps(default=...)``: arrays as lists, NumPy scalars as numbers, paths as strings."""
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def finite_or_none(obj):
    """``obj`` with every non-finite float (NaN, ±inf) replaced by ``None``, through dicts, lists and tuples.

    Strict JSON has no NaN: results that may hold one (a failed variant's error,
    an undefined order) are written through this.
    """
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, (float, np.floating)) and not np.isfinite(obj):
        return None
    return obj


def write_json(path: str | Path, obj) -> Path:
    """Write ``obj`` as indented JSON, atomically (NumPy values converted)."""
    return atomic_write_text(path, json.dumps(obj, indent=2, default=json_default, allow_nan=False) + "\n")
