"""Pinocchio's ``aba`` and ``rnea`` in a compiled C++ loop: the peer of benchmark 1.

A small C++ library (the source below) is compiled once against the
headers that the ``pin`` wheel ships (``cmeel.prefix/include``; Eigen from
there or from CasADi's bundled copy) and cached like every generated kernel
(:func:`equipoise.codegen.cache.load_library`: private directory, hash-verified, the verified file loaded).
Pinocchio is header-only templates here, compiled with ``-O3 -DNDEBUG``
(its own release flags) and hidden visibility (so nothing binds to the
Python module's copy of the same templates).  The build takes one and a
half to three minutes on two busy cores, once.  The cache key includes the
Pinocchio version and the include paths, so an upgraded wheel is rebuilt.

A model is copied joint by joint from the ``pinocchio.Model`` that
:func:`equipoise.export.pinocchio.to_pinocchio` built: parent, joint type
and axis, placement, and the joint's (already composite) inertia, so the
C++ loop runs on the same numbers; the benchmark checks that it agrees with
Pinocchio's Python ``aba``.  The export makes revolute and prismatic
joints about any axis (``...Unaligned``), which is all the copy supports;
a joint whose axis is exactly +x, +y or +z becomes Pinocchio's faster
aligned type (``JointModelRZ`` ...), as Pinocchio's URDF parser would make
it: the peer gets its best representation.  Joint
springs and dampers, which Pinocchio's algorithms do not model, are added
inside the loop (``tau - k (q - q0) - c v`` before ``aba``,
``+ k (q - q0) + c v`` after ``rnea``), so both sides compute the same
quantity: equipoise's ``forward_dynamics`` and ``inverse_dynamics``.
"""

from __future__ import annotations

import ctypes
import os
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from equipoise.codegen.cache import Compiler, find_compiler, load_library, lookup_library

SOURCE = r"""
// equipoise benchmark 1: Pinocchio aba / rnea over many inputs (@VERSION@)
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <exception>
#include <memory>
#include <string>

#define EQP_EXPORT extern "C" __attribute__((visibility("default")))

namespace {
struct Handle {
  pinocchio::Model model;
  std::unique_ptr<pinocchio::Data> data;
};
}  // namespace

EQP_EXPORT void* eqpin_new(const double* gravity) {
  Handle* h = new Handle();
  h->model.gravity = pinocchio::Motion(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]), Eigen::Vector3d::Zero());
  return h;
}

// kind 0/1: revolute/prismatic about/along any unit axis; 2-4: RX, RY, RZ; 5-7: PX, PY, PZ (axis ignored);
// R row-major; inertia = mass, lever (3), rotational inertia about the com (9)
EQP_EXPORT int eqpin_add_joint(void* hp, int parent, int kind, const double* axis, const double* R, const double* p,
                               const double* inertia) {
  Handle& h = *static_cast<Handle*>(hp);
  try {
    const Eigen::Vector3d ax(axis[0], axis[1], axis[2]);
    const pinocchio::SE3 X(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R),
                           Eigen::Vector3d(p[0], p[1], p[2]));
    const std::string name = "j" + std::to_string(h.model.njoints);
    pinocchio::JointIndex jid;
    switch (kind) {
      case 0: jid = h.model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(ax), X, name); break;
      case 1: jid = h.model.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(ax), X, name); break;
      case 2: jid = h.model.addJoint(parent, pinocchio::JointModelRX(), X, name); break;
      case 3: jid = h.model.addJoint(parent, pinocchio::JointModelRY(), X, name); break;
      case 4: jid = h.model.addJoint(parent, pinocchio::JointModelRZ(), X, name); break;
      case 5: jid = h.model.addJoint(parent, pinocchio::JointModelPX(), X, name); break;
      case 6: jid = h.model.addJoint(parent, pinocchio::JointModelPY(), X, name); break;
      case 7: jid = h.model.addJoint(parent, pinocchio::JointModelPZ(), X, name); break;
      default: return -1;
    }
    const Eigen::Matrix3d I = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(inertia + 4);
    h.model.appendBodyToJoint(jid, pinocchio::Inertia(inertia[0], Eigen::Vector3d(inertia[1], inertia[2], inertia[3]), I),
                              pinocchio::SE3::Identity());
    return static_cast<int>(jid);
  } catch (const std::exception&) {
    return -2;
  }
}

EQP_EXPORT int eqpin_finish(void* hp) {
  Handle& h = *static_cast<Handle*>(hp);
  h.data.reset(new pinocchio::Data(h.model));
  return h.model.nv;
}

EQP_EXPORT void eqpin_free(void* h) { delete static_cast<Handle*>(h); }

// A(:, j) = aba(q_j, v_j, tau_j - k (q_j - q0) - c v_j); column-major nv x n (nq == nv)
EQP_EXPORT void eqpin_aba(void* hp, const double* Q, const double* V, const double* T, const double* k,
                          const double* c, const double* q0, long long n, double* A) {
  Handle& h = *static_cast<Handle*>(hp);
  const int nv = h.model.nv;
  Eigen::VectorXd tau(nv);
  for (long long j = 0; j < n; ++j) {
    Eigen::Map<const Eigen::VectorXd> q(Q + j * nv, nv), v(V + j * nv, nv), t(T + j * nv, nv);
    for (int i = 0; i < nv; ++i) tau[i] = t[i] - k[i] * (q[i] - q0[i]) - c[i] * v[i];
    Eigen::Map<Eigen::VectorXd>(A + j * nv, nv) = pinocchio::aba(h.model, *h.data, q, v, tau);
  }
}

// T(:, j) = rnea(q_j, v_j, a_j) + k (q_j - q0) + c v_j
EQP_EXPORT void eqpin_rnea(void* hp, const double* Q, const double* V, const double* Acc, const double* k,
                           const double* c, const double* q0, long long n, double* T) {
  Handle& h = *static_cast<Handle*>(hp);
  const int nv = h.model.nv;
  for (long long j = 0; j < n; ++j) {
    Eigen::Map<const Eigen::VectorXd> q(Q + j * nv, nv), v(V + j * nv, nv), a(Acc + j * nv, nv);
    Eigen::Map<Eigen::VectorXd> t(T + j * nv, nv);
    t = pinocchio::rnea(h.model, *h.data, q, v, a);
    for (int i = 0; i < nv; ++i) t[i] += k[i] * (q[i] - q0[i]) + c[i] * v[i];
  }
}
"""

# the interface definitions of Pinocchio's header-only CMake target (pinocchio::pinocchio_headers)
_DEFINES = ("-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")


class PinocchioBuildUnavailable(RuntimeError):
    """The C++ loop cannot be built here (no C++ compiler, Pinocchio headers or Eigen)."""


@dataclass(frozen=True)
class BuildRecipe:
    source: str
    flags: tuple[str, ...]
    compiler: Compiler


def _pinocchio_prefix() -> tuple[Path, str]:
    try:
        import pinocchio
    except ImportError as exc:
        raise PinocchioBuildUnavailable("Pinocchio is not installed (pip install pin)") from exc
    for parent in Path(pinocchio.__file__).resolve().parents:
        if (parent / "include" / "pinocchio" / "algorithm" / "aba.hpp").is_file():
            return parent, pinocchio.__version__
    raise PinocchioBuildUnavailable(f"no Pinocchio headers above {pinocchio.__file__} "
                                    "(the 'pin' wheel ships them under cmeel.prefix/include)")


def _eigen_include(prefix: Path) -> Path:
    cands = [prefix / "include" / "eigen3"]
    try:
        import casadi
        cands.append(Path(casadi.__file__).parent / "include" / "eigen3")
    except ImportError:  # pragma: no cover - casadi is a dependency
        pass
    cands += [Path("/usr/include/eigen3"), Path("/usr/local/include/eigen3")]
    for c in cands:
        if (c / "Eigen" / "Core").is_file():
            return c
    raise PinocchioBuildUnavailable("no Eigen headers found (looked in " + ", ".join(map(str, cands)) + ")")


def recipe() -> BuildRecipe:
    """Source, flags and compiler of the C++ loop; raises :class:`PinocchioBuildUnavailable`."""
    cxx = find_compiler(os.environ.get("EQUIPOISE_CXX") or "g++") or find_compiler("c++")
    if cxx is None:
        raise PinocchioBuildUnavailable("no C++ compiler (g++/c++; or EQUIPOISE_COMPILE=0)")
    prefix, version = _pinocchio_prefix()
    eigen = _eigen_include(prefix)
    flags = ("-x", "c++", "-std=c++17", "-O3", "-DNDEBUG", "-fPIC", "-shared", "-w", "-fvisibility=hidden",
             "-fvisibility-inlines-hidden", "-Wl,-Bsymbolic", *_DEFINES, f"-I{prefix / 'include'}", f"-I{eigen}")
    src = SOURCE.replace("@VERSION@", f"pinocchio {version}, headers {prefix / 'include'}, eigen {eigen}")
    return BuildRecipe(src, flags, cxx)


def cached() -> bool:
    """Whether the library is already built and verified in the cache (compiles nothing)."""
    try:
        r = recipe()
    except PinocchioBuildUnavailable:
        return False
    return lookup_library(r.source, flags=r.flags, compiler=r.compiler) is not None


class PinocchioLoop:
    """The compiled loop library; :meth:`model` copies one exported Pinocchio model into it."""

    def __init__(self, lib: ctypes.CDLL):
        dptr = ctypes.POINTER(ctypes.c_double)
        lib.eqpin_new.argtypes, lib.eqpin_new.restype = [dptr], ctypes.c_void_p
        lib.eqpin_add_joint.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int, *[dptr] * 4]
        lib.eqpin_add_joint.restype = ctypes.c_int
        lib.eqpin_finish.argtypes, lib.eqpin_finish.restype = [ctypes.c_void_p], ctypes.c_int
        lib.eqpin_free.argtypes, lib.eqpin_free.restype = [ctypes.c_void_p], None
        for fn in (lib.eqpin_aba, lib.eqpin_rnea):
            fn.argtypes = [ctypes.c_void_p, *[dptr] * 6, ctypes.c_longlong, dptr]
            fn.restype = None
        self._lib = lib
        self.path = Path(lib._name)  # the verified file it was loaded from

    def model(self, pin_model, *, k, c, q0) -> "LoadedModel":
        """Copy ``pin_model`` (a ``pinocchio.Model``) with joint springs ``k, c, q0`` in Pinocchio ``v`` order."""
        if pin_model.nq != pin_model.nv:
            raise ValueError(f"C++ loop needs nq == nv; model has nq={pin_model.nq}, nv={pin_model.nv}")
        lib = self._lib
        dptr = ctypes.POINTER(ctypes.c_double)

        def arr(x):
            return np.ascontiguousarray(np.asarray(x, float).reshape(-1))

        gravity = arr(pin_model.gravity.linear)
        h = lib.eqpin_new(gravity.ctypes.data_as(dptr))
        loaded = LoadedModel(self, h, pin_model.nv, [arr(a) for a in (k, c, q0)])
        for i in range(1, pin_model.njoints):
            jm = pin_model.joints[i]
            kind, axis = _joint_kind(jm)
            X, I = pin_model.jointPlacements[i], pin_model.inertias[i]
            parts = [arr(axis), arr(X.rotation), arr(X.translation),
                     arr(np.r_[I.mass, I.lever, np.asarray(I.inertia).reshape(-1)])]
            jid = lib.eqpin_add_joint(h, int(pin_model.parents[i]), kind, *[a.ctypes.data_as(dptr) for a in parts])
            if jid != i:
                raise RuntimeError(f"C++ loop: adding joint {i} ({pin_model.names[i]}) returned {jid}")
        if lib.eqpin_finish(h) != pin_model.nv:
            raise RuntimeError("C++ loop: the copied model has the wrong number of velocities")
        return loaded


_UNALIGNED = {"JointModelRevoluteUnaligned": 0, "JointModelPrismaticUnaligned": 1}


def _joint_kind(jm) -> tuple[int, np.ndarray]:
    """The C++ copy's joint kind: aligned (RX..PZ) when the axis is +x, +y or +z, as Pinocchio's URDF parser does."""
    name = jm.shortname()
    if name not in _UNALIGNED:
        raise ValueError(f"C++ loop copies revolute/prismatic joints only, not {name}")
    axis = np.asarray(jm.extract().axis, float).reshape(3)
    for k in range(3):
        if np.array_equal(axis, np.eye(3)[k]):
            return 2 + 3 * _UNALIGNED[name] + k, axis
    return _UNALIGNED[name], axis


class LoadedModel:
    """One model in the C++ loop: ``aba(Q, V, T)`` and ``rnea(Q, V, A)`` over columns (nv × n, Fortran order)."""

    def __init__(self, loop: PinocchioLoop, handle: int, nv: int, springs: list[np.ndarray]):
        self._loop, self._h, self.nv, self._springs = loop, handle, nv, springs
        weakref.finalize(self, loop._lib.eqpin_free, handle)

    def _call(self, fn, X, Y, Z) -> np.ndarray:
        cols = [np.asfortranarray(np.asarray(a, float).reshape(self.nv, -1)) for a in (X, Y, Z)]
        n = cols[0].shape[1]
        if any(a.shape[1] != n for a in cols):
            raise ValueError("every input needs the same number of columns")
        out = np.empty((self.nv, n), order="F")
        dptr = ctypes.POINTER(ctypes.c_double)
        fn(self._h, *[a.ctypes.data_as(dptr) for a in cols], *[s.ctypes.data_as(dptr) for s in self._springs],
           n, out.ctypes.data_as(dptr))
        return out

    def aba(self, Q, V, T) -> np.ndarray:
        return self._call(self._loop._lib.eqpin_aba, Q, V, T)

    def rnea(self, Q, V, A) -> np.ndarray:
        return self._call(self._loop._lib.eqpin_rnea, Q, V, A)


def build(*, only_if_cached: bool = False) -> PinocchioLoop | None:
    """The loop library, compiling it when needed (or ``None`` with ``only_if_cached`` and no cached build).

    Raises :class:`PinocchioBuildUnavailable` when it cannot be built here.
    """
    r = recipe()
    if only_if_cached and lookup_library(r.source, flags=r.flags, compiler=r.compiler) is None:
        return None
    # load_library opens the very file it verified (or built): nothing can be swapped in between
    return PinocchioLoop(load_library(r.source, ctypes.CDLL, label="pinocchio_loop", flags=r.flags,
                                      compiler=r.compiler))
