"""Studies of the coupling schemes: errors against the monolithic reference, fitted orders, stability.

* :func:`trajectory_errors` — the ONE place where a co-simulated trajectory
  is compared with the reference (:func:`equipoise.results.compare.compare`);
* :func:`fit_order` — the slope of log error against log step (diffrax's
  ``test_ode_order``), skipping failed runs;
* :func:`convergence_study` — schemes × macro steps on one system;
* :func:`largest_stable_step` / :func:`stability_study` — bisection on the
  macro step for the largest one that runs without a
  :class:`~.errors.CouplingError`, as the equipment gets heavier and stiffer.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from equipoise.system.assembly import System, assemble
from equipoise.equipment.types import SpringMassDamper
from equipoise.integrate.steppers import NonFiniteStateError
from equipoise.model.builders import planar_chain
from equipoise.system.monolithic import SystemFunctions
from equipoise.results.compare import compare
from equipoise.results.compare import fit_order as _fit_order
from equipoise.results.trajectory import Trajectory
from equipoise.simulation.run import simulate
from equipoise.coupling.errors import CouplingError
from equipoise.coupling.interface import Partition, SubsystemMethod
from equipoise.coupling.master import ENERGY_BLOWUP, CosimResult, cosimulate
from equipoise.coupling.schemes import ORDERINGS, CouplingScheme, make_scheme

_SPEC = re.compile(r"^(zoh|extrapolate|iterate|implicit)(\d)?(?:-(.+))?$")


def parse_scheme(spec: str, *, degree: int | None = None, ordering: str | None = None) -> CouplingScheme:
    """A scheme from a label such as ``zoh``, ``zoh-gauss-seidel``, ``extrapolate1``, ``iterate2-aitken``,
    ``iterate2-w0.5`` or ``implicit2-c1`` (``parse_scheme(s.label).label == s.label``).

    ``degree`` and ``ordering`` are the defaults where the label leaves them out.
    """
    m = _SPEC.match(spec.strip().lower())
    if not m:
        raise ValueError(f"unknown scheme '{spec}'; use zoh, extrapolate, iterate or implicit, optionally with a "
                         "degree and a suffix (zoh-gauss-seidel, extrapolate1, iterate2-aitken, implicit2-c1)")
    name, deg, suffix = m.group(1), m.group(2), m.group(3)
    opts: dict = {}
    if name != "zoh" and (deg is not None or degree is not None):
        opts["degree"] = int(deg) if deg is not None else int(degree)
    elif name == "zoh" and deg is not None:
        raise ValueError(f"'{spec}': zoh has no degree")
    if name in ("zoh", "extrapolate"):
        o = {"gs": "gauss-seidel"}.get(suffix, suffix) if suffix else ordering
        if o is not None:
            if o not in ORDERINGS:
                raise ValueError(f"'{spec}': ordering must be one of {', '.join(ORDERINGS)}")
            opts["ordering"] = o
    elif suffix and name == "iterate":
        if suffix == "aitken":
            opts["relaxation"] = "aitken"
        elif suffix.startswith("w"):
            opts["relaxation"] = float(suffix[1:])
        else:
            raise ValueError(f"'{spec}': iterate's suffix is 'aitken' or 'w<relaxation>'")
    elif suffix and name == "implicit":
        if not (suffix.startswith("c") and suffix[1:].isdigit()):
            raise ValueError(f"'{spec}': implicit's suffix is 'c<corrections>'")
        opts["corrections"] = int(suffix[1:])
    return make_scheme(name, **opts)


def trajectory_errors(traj: Trajectory, reference: Trajectory, quantities=None) -> list[dict]:
    """Max-abs and RMS error (and its time) of each quantity of ``traj`` against ``reference``.

    The one place where a co-simulated run meets its reference:
    :func:`equipoise.results.compare.compare` on the run's grid (the
    reference is sampled there exactly when it shares the grid).
    """
    names = [n for n in (quantities or traj.names) if n in reference]
    return compare(traj, reference, names).rows()


def fit_order(dts, errors) -> float:
    """Slope of log(error) against log(dt) (:func:`equipoise.results.compare.fit_order`) over the
    finite, positive points; NaN with fewer than two."""
    dts, errors = np.asarray(dts, float), np.asarray(errors, float)
    ok = np.isfinite(errors) & (errors > 0)
    return _fit_order(dts[ok], errors[ok]) if np.unique(dts[ok]).size >= 2 else float("nan")


@dataclass
class ConvergenceStudy:
    """Rows ``scheme, dt, quantity, max_abs_error, rms_error``; failed runs in ``failures``."""

    rows: list[dict] = field(default_factory=list)
    failures: list[dict] = field(default_factory=list)
    runs: dict = field(default_factory=dict)          # (label, dt) -> CosimResult
    references: dict = field(default_factory=dict)    # dt -> Trajectory

    def errors(self, label: str, quantity: str) -> tuple[np.ndarray, np.ndarray]:
        """``(dts, max_abs_errors)`` of one scheme and quantity, dt ascending."""
        pts = sorted((r["dt"], r["max_abs_error"]) for r in self.rows
                     if r["scheme"] == label and r["quantity"] == quantity)
        return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])

    def orders(self, quantities) -> dict[str, dict[str, float]]:
        labels = dict.fromkeys(r["scheme"] for r in self.rows)
        return {lab: {q: fit_order(*self.errors(lab, q)) for q in quantities} for lab in labels}


def convergence_study(system: System, x0, *, t_end: float, schemes, dts, substeps: int = 1,
                      keep_runs: bool = True, reference_rtol: float = 1e-14,
                      compile: bool | None = None) -> ConvergenceStudy:
    """Every scheme at every macro step against the monolithic reference on the same grid.

    The reference is CVODES at ``reference_rtol`` (``atol`` 100× smaller, as the driven
    studies): at 1e-14 its own error over the thesis's 3 s is ~6e-12 rad in the horizontal
    case (measured against RK4 at 1e-4 s), at 1e-12 ~5e-10, at CVODES's usual 1e-10 ~2e-8.
    """
    part = Partition(system, equipment=SubsystemMethod(substeps=substeps))
    fns = SystemFunctions(system)
    out = ConvergenceStudy()
    for dt in dts:
        ref = simulate(system, x0, t_end=t_end, dt=dt, functions=fns, rtol=reference_rtol,
                       atol=1e-2 * reference_rtol)
        out.references[dt] = ref
        for sch in schemes:
            try:
                res: CosimResult = cosimulate(system, x0, t_end=t_end, dt=dt, scheme=sch, partition=part,
                                              functions=fns, compile=compile)
            except CouplingError as exc:
                out.failures.append({"scheme": sch.label, "dt": dt, "error": type(exc).__name__,
                                     "macro_step": exc.macro_step, "t": exc.t, "cause": exc.cause})
                continue
            if keep_runs:
                out.runs[(sch.label, dt)] = res
            for row in trajectory_errors(res.trajectory, ref):
                out.rows.append({"scheme": sch.label, "dt": dt, **row})
    return out


# -- stability -----------------------------------------------------------------------------------------
def smd_variant(*, mass: float, k: float, zeta: float | None = None, lengths=(1.2, 0.9), masses=(1.2, 0.8)):
    """The thesis's two-link arm with a spring-mass-damper of ``mass`` and ``k`` at the tip of link 2.

    The damping keeps the thesis's damping ratio ``ζ = 30 / (2 √(1000 · 0.2))`` unless ``zeta`` is given.
    """
    z = 30.0 / (2.0 * np.sqrt(1000.0 * 0.2)) if zeta is None else float(zeta)
    smd = SpringMassDamper("smd", "tip2", mass=mass, k=k, c=2.0 * z * np.sqrt(k * mass))
    return assemble(planar_chain(list(lengths), list(masses), name="two-link"), [smd])


def _stable_cosim(system, x0, scheme, H, *, steps, partition) -> bool:
    try:
        cosimulate(system, x0, t_end=steps * H, dt=H, scheme=scheme, partition=partition, compile=False)
        return True
    except CouplingError:
        return False


def _stable_monolithic(system, x0, H, *, steps, functions) -> bool:
    try:
        tr = simulate(system, x0, t_end=steps * H, dt=H, method="rk4", functions=functions, compile=False)
    except NonFiniteStateError:
        return False
    return tr.meta["energy"]["max_rel_balance_error"] <= ENERGY_BLOWUP


def largest_stable_step(is_stable, *, h_min: float = 1e-5, h_max: float = 0.05, iterations: int = 10) -> float:
    """Bisection (in log H) for the largest ``H`` in ``[h_min, h_max]`` with ``is_stable(H)``.

    Returns ``h_max`` when stable there, ``0.0`` when unstable even at ``h_min``; assumes one
    stability boundary in between.  The result is stable, within a factor
    ``(h_max/h_min)^(2^-iterations)`` of the boundary.
    """
    if is_stable(h_max):
        return h_max
    if not is_stable(h_min):
        return 0.0
    lo, hi = np.log(h_min), np.log(h_max)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if is_stable(float(np.exp(mid))) else (lo, mid)
    return float(np.exp(lo))


def stability_study(schemes, *, mass_ratios, stiffnesses, steps: int = 400, h_min: float = 1e-5,
                    h_max: float = 0.05, iterations: int = 8, substeps: int = 1, theta1: float = -np.pi / 4,
                    monolithic: bool = True, progress=None) -> list[dict]:
    """Largest stable macro step of each scheme (and of monolithic RK4) per equipment mass and stiffness.

    ``mass_ratios`` multiply link 2's mass (0.8 kg); a step is stable when ``steps`` macro steps from
    the thesis's start (θ1 = ``theta1``, at rest) run without a :class:`~.errors.CouplingError`.
    Runs use the VM (``compile=False``): every system is new, and short runs do not repay a build.
    """
    rows = []
    for ratio in mass_ratios:
        for k in stiffnesses:
            system = smd_variant(mass=0.8 * ratio, k=k)
            x0 = system.initial_state([theta1, 0.0])
            part = Partition(system, equipment=SubsystemMethod(substeps=substeps))
            found = {}
            for sch in schemes:
                found[sch.label] = largest_stable_step(
                    lambda H, s=sch: _stable_cosim(system, x0, s, H, steps=steps, partition=part),
                    h_min=h_min, h_max=h_max, iterations=iterations)
            if monolithic:
                fns = SystemFunctions(system)
                found["monolithic-rk4"] = largest_stable_step(
                    lambda H: _stable_monolithic(system, x0, H, steps=steps, functions=fns),
                    h_min=h_min, h_max=h_max, iterations=iterations)
            for label, H in found.items():
                rows.append({"scheme": label, "mass_ratio": ratio, "mass": 0.8 * ratio, "k": k, "H_max": H})
            if progress is not None:
                progress(ratio, k, found)
    return rows
