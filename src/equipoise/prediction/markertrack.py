"""Follow-mocap straight from markers: the marker-tracking objective term (no inverse-kinematics step).

:class:`MarkerTracking` integrates ``Σ_j w_j δ_j(t) ‖p_j(q(t)) − m_j(t)‖²`` (m²), where ``p_j(q)`` is the
world position of marker ``j``'s site on the body (the kernel's forward kinematics, on the same SX
symbols as the dynamics), ``m_j(t)`` the measured marker, ``w_j`` its weight and ``δ_j(t)`` 0 where the
marker was not seen.  The measured positions reach the NLP as parameters at the transcription's sample
times: a not-a-knot cubic spline through each marker's visible frames, and ``δ_j = 0`` at a sample time
whose frame interval has an end where the marker dropped out.  The equipment is coupled in exactly as for
any objective: the term sees the body's coordinates, the dynamics the whole system.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline

from equipoise.model.description import Model
from equipoise.prediction.objectives import Objective, PointSymbols
from equipoise.results.markers import MarkerData


@dataclass(frozen=True, eq=False)
class MarkerTracking(Objective):
    """``Σ∫ w_j δ_j ‖p_j(q) − m_j‖² dt`` over the markers on ``model``'s sites (module docstring).

    ``model`` is the body (a System's ``primary``) whose sites carry the markers; ``sites`` maps marker
    names to site names (default: the markers that have a site of the same name); ``weights`` per marker
    (default 1).
    """

    model: Model
    markers: MarkerData
    sites: Mapping[str, str] | None = None
    weights: Mapping[str, float] | None = None
    weight: float = 1.0
    label: str = field(default="track_markers")

    def mapping(self) -> dict[str, str]:
        """``{marker: site}`` of the markers tracked."""
        from equipoise.prediction.ik import marker_sites

        return marker_sites(self.model, self.markers, self.sites)

    def n_param(self, names) -> int:
        return 4 * len(self.mapping())  # per marker: its position (3) and its weight there (0 where unseen)

    def integrand(self, s: PointSymbols, p: ca.SX) -> ca.SX:
        from equipoise.dynamics.kinematics import forward_kinematics, sites_kinematics

        q = ca.vertcat(*[s.q[s.names.index(c)] for c in self.model.coordinate_names])
        mapping = self.mapping()
        kins = sites_kinematics(self.model, forward_kinematics(self.model, q), [mapping[m] for m in mapping])
        total = ca.SX(0)
        for j, k in enumerate(kins):
            total += p[4 * j + 3] * ca.sumsqr(k.p_WS - p[4 * j:4 * j + 3])
        return total

    def parameters(self, names, rotational, times) -> np.ndarray:
        mapping = self.mapping()
        w = {m: 1.0 for m in mapping}
        w.update({m: float(v) for m, v in dict(self.weights or {}).items()})
        t = np.asarray(times, float)
        frames = self.markers.time
        # the frame interval of each sample time; a sample on a frame uses that frame alone
        k = np.clip(np.searchsorted(frames, t, side="right") - 1, 0, frames.size - 1)
        on_frame = np.isclose(t, frames[k], rtol=0, atol=1e-9)
        k1 = np.where(on_frame, k, np.minimum(k + 1, frames.size - 1))
        out = np.zeros((4 * len(mapping), t.size))
        for j, m in enumerate(mapping):
            pos = self.markers.positions[:, self.markers.names.index(m)]
            seen = np.all(np.isfinite(pos), axis=1)
            if seen.sum() >= 2:
                out[4 * j:4 * j + 3] = CubicSpline(frames[seen], pos[seen], axis=0)(t).T
            out[4 * j + 3] = w[m] * (seen[k] & seen[k1])
        return out

    def problems(self, names, torque_limits, horizon) -> list[str]:
        out = super().problems(names, torque_limits, horizon)
        missing = [c for c in self.model.coordinate_names if c not in names]
        if missing:
            out.append(f"objectives.{self.label}: the body's coordinates {missing} are not the problem's "
                       f"({', '.join(names)})")
        try:
            mapping = self.mapping()
        except ValueError as exc:
            return out + [f"objectives.{self.label}: {exc}"]
        for m, v in dict(self.weights or {}).items():
            if m not in mapping:
                out.append(f"objectives.{self.label}.weights: '{m}' is not a marker on the model ({list(mapping)})")
            elif not (np.isfinite(v) and v >= 0):
                out.append(f"objectives.{self.label}.weights.{m}: must be a number >= 0, got {v}")
        t = self.markers.time
        if t[0] > 1e-12 or t[-1] < horizon - 1e-9:
            out.append(f"objectives.{self.label}: the markers cover [{t[0]}, {t[-1]}] s, not the horizon "
                       f"[0, {horizon}] s")
        return out
