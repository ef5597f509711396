"""Reading an OpenSim 4 ``.osim`` document with the standard library: components, frames, transform functions.

The tree is built from this by :mod:`equipoise.model.osim`.  What is read here:

* component paths: ``/ground``, ``/bodyset/<body>``, ``/jointset/<joint>/<frame>``, frames in a body's or
  the model's ``<components>``, and socket paths relative to their owner (``..``, a frame's own name);
* every ``PhysicalOffsetFrame`` as a pose ``(R, p)`` on a body (or the ground), composed down the chain
  of offset frames; OpenSim's ``orientation`` is a body-fixed x-y-z rotation sequence;
* a ``TransformAxis`` function as ``("linear", slope, intercept)``, ``("constant", value)`` (a
  ``MultiplierFunction`` of either is scaled), ``("spline", x, y)`` for ``SimmSpline`` (evaluated by
  :func:`simm_spline`), or ``("other", tag)`` for any other function.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from equipoise.errors import ModelImportError

Pose = tuple[np.ndarray, np.ndarray]
"""``(R, p)``: a frame's orientation and origin in another frame."""


def numbers(el, tag: str, n: int | None, where: str, default=None) -> np.ndarray:
    """The whitespace-separated numbers of ``el``'s child ``tag`` (``n`` of them, or any count)."""
    child = el.find(tag)
    if child is None or child.text is None or not child.text.strip():
        if default is not None:
            return np.array(default, float)
        raise ModelImportError(f"{where}: no <{tag}>")
    try:
        out = np.array([float(x) for x in child.text.split()], float)
    except ValueError:
        raise ModelImportError(f"{where}: <{tag}> is not numbers: {child.text.strip()!r}") from None
    if n is not None and out.size != n:
        raise ModelImportError(f"{where}: <{tag}> needs {n} numbers, got {out.size}")
    if not np.all(np.isfinite(out)):
        raise ModelImportError(f"{where}: <{tag}> has non-finite values")
    return out


def text(el, tag: str, default: str = "") -> str:
    child = el.find(tag)
    return default if child is None or child.text is None else child.text.strip()


def rot_xyz(a: float, b: float, c: float) -> np.ndarray:
    """``Rx(a) Ry(b) Rz(c)``: OpenSim's body-fixed x-y-z ``orientation``."""
    return axis_rotation([1, 0, 0], a) @ axis_rotation([0, 1, 0], b) @ axis_rotation([0, 0, 1], c)


def axis_rotation(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def compose(X: Pose, Y: Pose) -> Pose:
    return X[0] @ Y[0], X[1] + X[0] @ Y[1]


def inverse(X: Pose) -> Pose:
    return X[0].T, -X[0].T @ X[1]


IDENTITY: Pose = (np.eye(3), np.zeros(3))


def read_document(path: Path) -> ET.Element:
    """The ``<Model>`` element of an OpenSim 4 document; older layouts are refused, naming the version."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelImportError(f"{path}: not well-formed XML: {exc}") from None
    if root.tag != "OpenSimDocument" or root.find("Model") is None:
        raise ModelImportError(f"{path}: not an OpenSim model (expected <OpenSimDocument><Model>)")
    version = root.get("Version", "")
    if not version.isdigit() or int(version) < 40000:
        raise ModelImportError(f"{path}: OpenSimDocument Version={version or '?'} is the OpenSim 3 layout (joints "
                               "inside bodies); open the model in OpenSim 4 and save it to convert it")
    return root.find("Model")


@dataclass(frozen=True)
class Frame:
    """A frame component: ``parent`` is the path of the frame it is offset from (None for a body or ground)."""

    path: str
    parent: str | None
    X: Pose  # pose in the parent frame


def _join(owner: str, rel: str) -> str:
    parts = [] if rel.startswith("/") else [p for p in owner.split("/") if p]
    for p in rel.split("/"):
        if p in ("", "."):
            continue
        if p == "..":
            if parts:
                parts.pop()
        else:
            parts.append(p)
    return "/" + "/".join(parts)


class Frames:
    """Every physical frame of the model by path, and the resolution of socket paths to body poses."""

    def __init__(self, model_el: ET.Element, path: Path):
        self.file = path
        self.frames: dict[str, Frame] = {"/ground": Frame("/ground", None, IDENTITY)}
        self.bodies: list[str] = []
        for b in _objects(model_el, "BodySet"):
            bpath = f"/bodyset/{b.get('name')}"
            self.frames[bpath] = Frame(bpath, None, IDENTITY)
            self.bodies.append(b.get("name"))
            self._offsets(b.find("components"), bpath)
        for j in _objects(model_el, "JointSet"):
            self._offsets(j.find("frames"), f"/jointset/{j.get('name')}")
        self._offsets(model_el.find("components"), "")

    def _offsets(self, container, owner: str) -> None:
        if container is None:
            return
        for f in container.findall("PhysicalOffsetFrame"):
            fpath = f"{owner}/{f.get('name')}"
            where = f"{self.file}: frame {fpath}"
            parent = text(f, "socket_parent") or text(f, "socket_parent_frame")
            if not parent:
                raise ModelImportError(f"{where}: no <socket_parent>")
            R = rot_xyz(*numbers(f, "orientation", 3, where, default=[0, 0, 0]))
            p = numbers(f, "translation", 3, where, default=[0, 0, 0])
            self.frames[fpath] = Frame(fpath, _join(fpath, parent), (R, p))

    def resolve(self, owner: str, socket: str, where: str) -> str:
        """The absolute path of the frame a socket names (relative to ``owner``; a unique name as a fallback)."""
        for cand in (_join(owner, socket), _join(owner + "/x", socket)):
            if cand in self.frames:
                return cand
        named = [p for p in self.frames if p.rsplit("/", 1)[-1] == socket.rsplit("/", 1)[-1]]
        if len(named) == 1:
            return named[0]
        raise ModelImportError(f"{where}: no frame '{socket}'")

    def on_body(self, fpath: str, where: str) -> tuple[str | None, Pose]:
        """``(body name or None for the ground, pose of the frame in that body)``."""
        X, seen = IDENTITY, set()
        while True:
            if fpath in seen:
                raise ModelImportError(f"{where}: frames offset from each other in a loop ({fpath})")
            seen.add(fpath)
            f = self.frames.get(fpath)
            if f is None:
                raise ModelImportError(f"{where}: no frame '{fpath}'")
            if f.parent is None:
                return (None if fpath == "/ground" else fpath.split("/")[2]), X
            X = compose(f.X, X)
            fpath = f.parent


def _objects(model_el, set_tag: str) -> list[ET.Element]:
    s = model_el.find(set_tag)
    objs = None if s is None else s.find("objects")
    return [] if objs is None else list(objs)


def objects(model_el, set_tag: str) -> list[ET.Element]:
    """The elements in a model set's ``<objects>`` (``BodySet``, ``JointSet``, ``ForceSet``...)."""
    return _objects(model_el, set_tag)


def transform_function(ta: ET.Element, where: str):
    """A ``TransformAxis``'s function (see the module docstring)."""
    fns = [c for c in ta if c.tag not in ("coordinates", "axis")]
    if not fns:
        return ("constant", 0.0)
    return _function(fns[0], where)


def _function(fn: ET.Element, where: str):
    tag = fn.tag
    if tag == "LinearFunction":
        c = numbers(fn, "coefficients", 2, where)
        return ("linear", float(c[0]), float(c[1]))
    if tag == "Constant":
        return ("constant", float(numbers(fn, "value", 1, where)[0]))
    if tag == "MultiplierFunction":
        inner = fn.find("function")
        inner = None if inner is None or len(inner) == 0 else inner[0]
        scale = float(numbers(fn, "scale", 1, where, default=[1.0])[0])
        if inner is None:
            return ("constant", 0.0)
        f = _function(inner, where)
        if f[0] == "linear":
            return ("linear", scale * f[1], scale * f[2])
        if f[0] == "constant":
            return ("constant", scale * f[1])
        if f[0] == "spline":
            return ("spline", f[1], scale * f[2])
        return f
    if tag == "SimmSpline":
        x, y = numbers(fn, "x", None, where), numbers(fn, "y", None, where)
        if x.size != y.size or x.size < 2 or np.any(np.diff(x) <= 0):
            raise ModelImportError(f"{where}: {tag} needs as many increasing x as y values (at least 2)")
        return ("spline", x, y)
    return ("other", tag)


def simm_spline(x: np.ndarray, y: np.ndarray, t: float) -> float:
    """OpenSim's ``SimmSpline`` through ``(x, y)`` at ``t``.

    A cubic spline whose end conditions (Forsythe, Malcolm and Moler's) give its first and last pieces
    the third derivative of the cubic through the first (last) four points, zero with three points; a
    straight line with two.  Outside ``[x_0, x_n]`` it goes on straight with the end slope.
    """
    n = x.size
    h = np.diff(x)
    slope = np.diff(y) / h
    if n == 2:
        return float(y[0] + slope[0] * (t - x[0]))
    A = np.zeros((n, n))
    r = np.zeros(n)
    for i in range(1, n - 1):  # continuity of the second derivative, in s_i = y''(x_i) / 6
        A[i, i - 1], A[i, i], A[i, i + 1] = h[i - 1], 2 * (h[i - 1] + h[i]), h[i]
        r[i] = slope[i] - slope[i - 1]
    A[0, 0], A[0, 1], A[-1, -2], A[-1, -1] = -h[0], h[0], h[-1], -h[-1]
    if n > 3:
        def third(k):  # the third divided difference f[x_k .. x_k+3]
            d2a = (slope[k + 1] - slope[k]) / (x[k + 2] - x[k])
            d2b = (slope[k + 2] - slope[k + 1]) / (x[k + 3] - x[k + 1])
            return (d2b - d2a) / (x[k + 3] - x[k])
        r[0], r[-1] = h[0] ** 2 * third(0), -h[-1] ** 2 * third(n - 4)
    s = np.linalg.solve(A, r)
    if t <= x[0]:
        return float(y[0] + (t - x[0]) * (slope[0] - h[0] * (s[1] + 2 * s[0])))
    if t >= x[-1]:
        return float(y[-1] + (t - x[-1]) * (slope[-1] + h[-1] * (s[-2] + 2 * s[-1])))
    i = min(int(np.searchsorted(x, t, side="right") - 1), n - 2)
    dx = t - x[i]
    b = slope[i] - h[i] * (s[i + 1] + 2 * s[i])
    return float(y[i] + dx * (b + dx * (3 * s[i] + dx * (s[i + 1] - s[i]) / h[i])))
