"""De Leva (1996) segment inertia parameters: Table 4, as printed.

P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
*J. Biomechanics* 29(9), 1223-1230 (1996), Table 4.  Every row holds, for the
mean young adult Caucasian of each sex (male 1741 mm, 73.0 kg; female 1735 mm,
61.9 kg):

* the two endpoints, ``origin`` first (landmark abbreviations as in the paper:
  VERT vertex, MIDG mid-gonion, CERV cervicale (C7), SUPR suprasternale, XYPH
  xiphion, OMPH omphalion, MIDS mid-shoulder, MIDH mid-hip, SJC/EJC/WJC/HJC/KJC/AJC
  shoulder, elbow, wrist, hip, knee and ankle joint centres, MET3 3rd
  metacarpale, DAC3 3rd dactylion, STYL radial stylion, LMAL lateral malleolus,
  SPHY tibial sphyrion, HEEL pternion, TTIP acropodion);
* the mean segment length (mm), the segment mass (% of body mass), the
  longitudinal position of the centre of mass (% of the length, **measured
  from the origin**), and the radii of gyration about the sagittal,
  transverse and longitudinal axes through the centre of mass (% of the
  length).

The axes follow anatomical naming: the *sagittal* axis is the
antero-posterior one (rotation in the frontal plane), the *transverse* axis
the medio-lateral one (rotation in the sagittal plane, the one a planar
sagittal model uses), the *longitudinal* axis the segment's own.

Each number was read against two independent transcriptions of the table
(a MATLAB lookup table and a tab-separated copy in a biomechanics course's
data folder); the three agree on every entry used here.  Two public
implementations are known to differ from the table:

* one places the upper-arm and forearm centres of mass at ``1 - CM`` from the
  proximal joint (i.e. measured from the elbow and wrist); the table's origin
  for those rows is the proximal joint (SJC, EJC), so the centre of mass lies
  57.72 % (male upper arm) of the way from the shoulder to the elbow;
* one gives the female head 6.69 % instead of the printed 6.68 %, which makes
  the female masses sum to 100 %; as printed they sum to 99.99 %, and
  :func:`mass_fractions` rescales them (see there).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal, Mapping

Sex = Literal["male", "female"]

REFERENCE_STATURE = MappingProxyType({"male": 1.741, "female": 1.735})
"""Mean stature (m) of de Leva's samples: the lengths of :data:`TABLE` are theirs."""

REFERENCE_MASS = MappingProxyType({"male": 73.0, "female": 61.9})
"""Mean body mass (kg) of de Leva's samples."""


@dataclass(frozen=True)
class Row:
    """One row of Table 4 for one sex (lengths in metres, every other number a fraction)."""

    segment: str
    origin: str
    other: str
    length: float
    mass: float
    com: float
    r_sagittal: float
    r_transverse: float
    r_longitudinal: float


# segment, origin, other: (length mm, mass %, CM %, r_sag %, r_trans %, r_long %) for male, female
_TABLE4 = (
    # upper part of Table 4
    ("head", "VERT", "MIDG", (203.3, 6.94, 59.76, 36.2, 37.6, 31.2), (200.2, 6.68, 58.94, 33.0, 35.9, 31.8)),
    ("trunk", "SUPR", "MIDH", (531.9, 43.46, 44.86, 37.2, 34.7, 19.1), (529.3, 42.57, 41.51, 35.7, 33.9, 17.1)),
    ("upper_trunk", "SUPR", "XYPH", (170.7, 15.96, 29.99, 71.6, 45.4, 65.9), (142.5, 15.45, 20.77, 74.6, 50.2, 71.8)),
    ("mid_trunk", "XYPH", "OMPH", (215.5, 16.33, 45.02, 48.2, 38.3, 46.8), (205.3, 14.65, 45.12, 43.3, 35.4, 41.5)),
    ("lower_trunk", "OMPH", "MIDH", (145.7, 11.17, 61.15, 61.5, 55.1, 58.7), (181.5, 12.47, 49.20, 43.3, 40.2, 44.4)),
    ("upper_arm", "SJC", "EJC", (281.7, 2.71, 57.72, 28.5, 26.9, 15.8), (275.1, 2.55, 57.54, 27.8, 26.0, 14.8)),
    ("forearm", "EJC", "WJC", (268.9, 1.62, 45.74, 27.6, 26.5, 12.1), (264.3, 1.38, 45.59, 26.1, 25.7, 9.4)),
    ("hand", "WJC", "MET3", (86.2, 0.61, 79.00, 62.8, 51.3, 40.1), (78.0, 0.56, 74.74, 53.1, 45.4, 33.5)),
    ("thigh", "HJC", "KJC", (422.2, 14.16, 40.95, 32.9, 32.9, 14.9), (368.5, 14.78, 36.12, 36.9, 36.4, 16.2)),
    ("shank", "KJC", "LMAL", (434.0, 4.33, 44.59, 25.5, 24.9, 10.3), (432.3, 4.81, 44.16, 27.1, 26.7, 9.3)),
    ("foot", "HEEL", "TTIP", (258.1, 1.37, 44.15, 25.7, 24.5, 12.4), (228.3, 1.29, 40.14, 29.9, 27.9, 13.9)),
    # lower part: the same segments between other endpoints
    ("head_cerv", "VERT", "CERV", (242.9, 6.94, 50.02, 30.3, 31.5, 26.1), (243.7, 6.68, 48.41, 27.1, 29.5, 26.1)),
    ("trunk_cerv", "CERV", "MIDH", (603.3, 43.46, 51.38, 32.8, 30.6, 16.9), (614.8, 42.57, 49.64, 30.7, 29.2, 14.7)),
    ("trunk_mids", "MIDS", "MIDH", (515.5, 43.46, 43.10, 38.4, 35.8, 19.7), (497.9, 42.57, 37.82, 37.9, 36.1, 18.2)),
    ("upper_trunk_cerv", "CERV", "XYPH", (242.1, 15.96, 50.66, 50.5, 32.0, 46.5),
     (228.0, 15.45, 50.50, 46.6, 31.4, 44.9)),
    ("forearm_styl", "EJC", "STYL", (266.9, 1.62, 46.08, 27.8, 26.7, 12.2), (262.4, 1.38, 45.92, 26.3, 25.9, 9.5)),
    ("hand_dac3", "WJC", "DAC3", (187.9, 0.61, 36.24, 28.8, 23.5, 18.4), (170.1, 0.56, 34.27, 24.4, 20.8, 15.4)),
    ("hand_styl_dac3", "STYL", "DAC3", (189.9, 0.61, 36.91, 28.5, 23.3, 18.2),
     (172.0, 0.56, 35.02, 24.1, 20.6, 15.2)),
    ("hand_styl_met3", "STYL", "MET3", (88.2, 0.61, 79.48, 61.4, 50.2, 39.2), (79.9, 0.56, 75.34, 51.9, 44.3, 32.7)),
    ("shank_ajc", "KJC", "AJC", (440.3, 4.33, 43.95, 25.1, 24.6, 10.2), (438.6, 4.81, 43.52, 26.7, 26.3, 9.2)),
    ("shank_sphy", "KJC", "SPHY", (427.7, 4.33, 45.24, 25.8, 25.3, 10.5), (426.0, 4.81, 44.81, 27.5, 27.1, 9.4)),
)


def _rows(sex_index: int) -> Mapping[str, Row]:
    out = {}
    for seg, origin, other, *vals in _TABLE4:
        L, m, cm, rs, rt, rl = vals[sex_index]
        out[seg] = Row(seg, origin, other, L / 1000.0, m / 100.0, cm / 100.0, rs / 100.0, rt / 100.0, rl / 100.0)
    return MappingProxyType(out)


TABLE: Mapping[str, Mapping[str, Row]] = MappingProxyType({"male": _rows(0), "female": _rows(1)})
"""``TABLE[sex][segment]``: the rows of Table 4, as printed."""

WHOLE_BODY = ("head", "trunk", "upper_arm", "forearm", "hand", "thigh", "shank", "foot")
"""The segments that partition the body (the paired ones counted twice)."""

PAIRED = ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")


def printed_mass_sum(sex: Sex) -> float:
    """Sum of the printed mass fractions over the whole body: 1.0000 (male), 0.9999 (female)."""
    rows = table(sex)
    return sum(rows[s].mass * (2 if s in PAIRED else 1) for s in WHOLE_BODY)


def table(sex: str) -> Mapping[str, Row]:
    """The rows of one sex; ``sex`` is ``"male"`` or ``"female"``."""
    try:
        return TABLE[sex]
    except KeyError:
        raise ValueError(f"sex must be 'male' or 'female', got {sex!r}") from None


def mass_fractions(sex: Sex) -> dict[str, float]:
    """Segment mass fractions rescaled so that the whole body sums to exactly one.

    The printed female fractions sum to 0.9999 (rounding in the paper); each is
    divided by that sum, a change of 1e-4 relative, so that a model built for
    a body mass has exactly that mass.  The male ones sum to one already.
    """
    rows = table(sex)
    total = printed_mass_sum(sex)
    return {s: r.mass / total for s, r in rows.items()}
