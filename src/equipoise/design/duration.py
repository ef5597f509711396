"""The task's duration as a sensitivity parameter.

The horizon ``T`` changes the NLP's structure, not a symbol in it: the
transcription's interval ``h = T/N``, its quadrature weights, interpolants
and defects, and the time of the final target (which moves with ``T``;
waypoints keep their times).  With the decision vector held at the optimum
``w*``, the NLP's functions depend smoothly (polynomially) on ``T``; their
derivatives ``∂f/∂T``, ``∂g/∂T`` and ``∂(∇_w L)/∂T`` are taken by central
differences of the design NLP rebuilt at ``T ± δ`` and *evaluated* at ``w*``
(no re-solve), and enter the same KKT solve as the other parameters
(:class:`~equipoise.design.sensitivity.ExtraParameter`).  The trajectory's
derivative is reported at fixed normalised time ``t/T`` (the samples move with ``T``).
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from equipoise.design.formulation import DesignNLP
from equipoise.errors import SensitivityError
from equipoise.design.parameters import DesignParameter
from equipoise.design.sensitivity import ExtraParameter

DURATION = "duration"
REL_STEP = 1e-5  # δ / T: the functions are polynomials in h, so truncation is O(δ²) and round-off ~1e-11/δ


def duration_parameter(problem) -> DesignParameter:
    return DesignParameter(DURATION, "duration", (), float(problem.horizon), 0.0, np.inf, -1, "s")


def _with_horizon(problem, T: float):
    final = None if problem.final is None else replace(problem.final, time=T)
    return replace(problem, horizon=T, final=final)


def duration_extra(dnlp: DesignNLP, w, theta, lam_g) -> tuple[ExtraParameter, object]:
    """``(the ExtraParameter of the duration, dΦ/dT)`` at the optimum ``w`` of ``dnlp``."""
    form = dnlp.form
    T = float(form.problem.horizon)
    d = REL_STEP * T
    z = np.r_[np.asarray(w, float), np.asarray(theta, float)]
    out = []
    for Tp in (T + d, T - d):
        other = DesignNLP(_with_horizon(form.problem, Tp), form.params, form.transcription)
        if other.ng != dnlp.ng or other.nw != dnlp.nw:
            raise SensitivityError(f"the NLP's structure changes with the duration near T = {T} s")
        fn = other.codesign_functions()
        f, gf = fn["grad_f"](z, ca.DM(0, 1))
        g, J = fn["jac_g"](z, ca.DM(0, 1))
        grad_L = np.asarray(gf, float).ravel()[:dnlp.nw] + np.asarray(
            ca.mtimes(J[:, :dnlp.nw].T, ca.DM(lam_g)), float).ravel()
        out.append((float(f), np.asarray(g, float).ravel(), grad_L, other.form.grid.Phi))
    (fp, gp, Lp, Pp), (fm, gm, Lm, Pm) = out
    extra = ExtraParameter(DURATION, (fp - fm) / (2 * d), (gp - gm) / (2 * d), (Lp - Lm) / (2 * d))
    return extra, (Pp - Pm) / (2 * d)
