"""Implausible magnitudes in a scenario: refused before any check computes with them.

Every number a scenario holds is an SI quantity of a body carrying equipment
(m, kg, s, rad, N/m, ...); a length of ``1e200`` is a typo or an attack, and
its square overflows in the builders.
"""

from __future__ import annotations

from equipoise.scenario.schema import number_literal

Problems = list[tuple[tuple, str]]
LARGEST = 1e12  # beyond this in SI units a value is a mistake (a stiffness of 1e12 N/m is already rigid)


def magnitude_problems(raw) -> Problems:
    """Numbers larger than :data:`LARGEST` in magnitude, anywhere in the raw document."""
    p: Problems = []
    stack, seen = [((), raw)], set()
    while stack:
        loc, node = stack.pop()
        if isinstance(node, (dict, list)):
            if id(node) in seen:  # an alias: its values are reported where first met
                continue
            seen.add(id(node))
            items = node.items() if isinstance(node, dict) else enumerate(node)
            stack.extend((loc + (k,), v) for k, v in items if isinstance(k, (str, int)))
        elif isinstance(node, str) and loc[-1:] not in (("name",), ("description",)) and \
                isinstance(number_literal(node), float):  # '1e200': a number to the schema
            stack.append((loc, number_literal(node)))
        elif isinstance(node, (int, float)) and not isinstance(node, bool) and node == node:
            x = abs(node)  # an int may exceed any float; inf and nan are the schema's to report
            if x > LARGEST and (isinstance(node, int) or x != float("inf")):
                p.append((loc, f"implausible magnitude {float(min(x, 1e308)):g} (more than {LARGEST:g} in SI units)"))
    return sorted(p, key=lambda e: str(e[0]))
