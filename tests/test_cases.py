"""The built-in cases: the thesis's tables and initial positions."""

import numpy as np
import pytest

from equipoise.cases import CASES, INITIAL_ANGLES, get_case
from equipoise.cases.builtin import VARIANTS

THESIS = [n for n in CASES if VARIANTS[n] == tuple(INITIAL_ANGLES)]


@pytest.mark.parametrize("name", list(CASES))
def test_default_variant_is_the_one_built(name):
    """``Case.default_variant`` names the variant that ``get_case(name)`` builds."""
    c = get_case(name)
    assert c.default_variant in VARIANTS[name]
    if name in THESIS:
        assert c.x0[0] == INITIAL_ANGLES[c.default_variant]
    np.testing.assert_array_equal(get_case(name, c.default_variant).x0, c.x0)


def test_every_variant_starts_at_rest_at_its_angle():
    assert THESIS == ["one-link", "one-link-smd", "two-link-smd"]
    for name in THESIS:
        for variant, th1 in INITIAL_ANGLES.items():
            c = get_case(name, variant)
            n = c.system.nq
            assert c.x0[0] == th1 and not np.any(c.x0[1:n]) and not np.any(c.x0[n:])
    with pytest.raises(KeyError, match="unknown initial position"):
        get_case("one-link", "sideways")
    with pytest.raises(KeyError, match="unknown case"):
        get_case("three-link")
