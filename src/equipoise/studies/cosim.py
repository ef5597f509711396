"""Studies of the coupling schemes: errors against the monolithic reference, fitted orders, stability.

* :func:`convergence_study` — schemes × macro steps on one system, compared
  with the monolithic reference by :func:`equipoise.results.compare.compare`
  (``errors.csv`` rows), orders fitted by
  :func:`equipoise.results.compare.fit_orders` above the reference's error
  floor (:mod:`equipoise.studies.reference`);
* :func:`largest_stable_step` / :func:`stability_study` — bisection on the
  macro step for the largest one that runs without a
  :class:`~.errors.CouplingError`, as the equipment gets heavier and stiffer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from equipoise.system.assembly import System, assemble
from equipoise.equipment.types import SpringMassDamper
from equipoise.integrate.steppers import NonFiniteStateError
from equipoise.model.builders import planar_chain
from equipoise.system.monolithic import SystemFunctions
from equipoise.results.compare import compare, fit_orders
from equipoise.simulation.run import simulate
from equipoise.coupling.errors import CouplingError
from equipoise.coupling.interface import Partition, SubsystemMethod
from equipoise.coupling.master import ENERGY_BLOWUP, CosimResult, cosimulate
from equipoise.studies.reference import error_floor, reference_runs

FAILURE_COLUMNS = ("case", "method", "dt", "error", "macro_step", "t", "cause")


@dataclass
class ConvergenceStudy:
    """``errors.csv`` rows (``method`` is the scheme's label); failed runs in ``failures``.

    ``floors`` is the reference's error floor per quantity (:func:`~equipoise.studies.reference.error_floor`).
    """

    rows: list[dict] = field(default_factory=list)
    failures: list[dict] = field(default_factory=list)
    runs: dict = field(default_factory=dict)          # (label, dt) -> CosimResult
    references: dict = field(default_factory=dict)    # dt -> Trajectory
    floors: dict = field(default_factory=dict)        # quantity -> error floor

    def errors(self, label: str, quantity: str) -> tuple[np.ndarray, np.ndarray]:
        """``(dts, max_abs_errors)`` of one scheme and quantity, dt ascending."""
        pts = sorted((r["dt"], r["max_abs_error"]) for r in self.rows
                     if r["method"] == label and r["quantity"] == quantity)
        return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])

    def order_records(self, quantities) -> list[dict]:
        """:func:`~equipoise.results.compare.fit_orders` of ``quantities``, above the reference's floor."""
        return fit_orders([r for r in self.rows if r["quantity"] in set(quantities)], floors=self.floors)

    def orders(self, quantities) -> dict[str, dict[str, float | None]]:
        """``{scheme: {quantity: fitted order}}`` (``None`` where fewer than two steps are above the floor)."""
        out: dict[str, dict] = {}
        for o in self.order_records(quantities):
            out.setdefault(o["method"], {})[o["quantity"]] = o["fitted_order"]
        return out


def convergence_study(system: System, x0, *, t_end: float, schemes, dts, substeps: int = 1,
                      keep_runs: bool = True, reference_rtol: float = 1e-14, label: str = "",
                      compile: bool | None = None) -> ConvergenceStudy:
    """Every scheme at every macro step against the monolithic reference on the same grid.

    The reference is CVODES at ``reference_rtol`` (``atol`` 100× smaller, as the driven
    studies): at 1e-14 its own error over the thesis's 3 s is ~6e-12 rad in the horizontal
    case (measured against RK4 at 1e-4 s), at 1e-12 ~5e-10, at CVODES's usual 1e-10 ~2e-8.
    ``label`` is the rows' ``case``.
    """
    part = Partition(system, equipment=SubsystemMethod(substeps=substeps))
    fns = SystemFunctions(system)
    out = ConvergenceStudy()
    rtol, atol = reference_rtol, 1e-2 * reference_rtol
    out.references = reference_runs(system, x0, t_end=t_end, dts=dts, rtol=rtol, atol=atol, functions=fns)
    for dt, ref in out.references.items():
        for sch in schemes:
            try:
                res: CosimResult = cosimulate(system, x0, t_end=t_end, dt=dt, scheme=sch, partition=part,
                                              functions=fns, compile=compile)
            except CouplingError as exc:
                out.failures.append({"case": label, "method": sch.label, "dt": dt, "error": type(exc).__name__,
                                     "macro_step": exc.macro_step, "t": exc.t, "cause": exc.cause})
                continue
            if keep_runs:
                out.runs[(sch.label, dt)] = res
            out.rows += compare(res.trajectory, ref).rows(method=sch.label, dt=dt, case=label)
    if out.rows:
        finest = min(out.references)
        quantities = list(dict.fromkeys(r["quantity"] for r in out.rows))
        out.floors = error_floor(system, x0, out.references[finest], quantities, t_end=t_end, dt=finest,
                                 rtol=rtol, atol=atol, functions=fns)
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
    ``progress(row)`` sees each row as it is found (``len(mass_ratios) · len(stiffnesses) ·
    (len(schemes) + monolithic)`` rows in all).
    """
    rows = []
    for ratio in mass_ratios:
        for k in stiffnesses:
            system = smd_variant(mass=0.8 * ratio, k=k)
            x0 = system.initial_state([theta1, 0.0])
            part = Partition(system, equipment=SubsystemMethod(substeps=substeps))
            tests = [(sch.label, lambda H, s=sch: _stable_cosim(system, x0, s, H, steps=steps, partition=part))
                     for sch in schemes]
            if monolithic:
                fns = SystemFunctions(system)
                tests.append(("monolithic-rk4", lambda H: _stable_monolithic(system, x0, H, steps=steps,
                                                                           functions=fns)))
            for label, is_stable in tests:
                H = largest_stable_step(is_stable, h_min=h_min, h_max=h_max, iterations=iterations)
                rows.append({"scheme": label, "mass_ratio": ratio, "mass": 0.8 * ratio, "k": k, "H_max": H})
                if progress is not None:
                    progress(rows[-1])
    return rows
