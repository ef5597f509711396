"""Built-in validation cases."""

from equipoise.cases.builtin import CASES, INITIAL_ANGLES, SMD_PARAMETERS, Case, get_case

__all__ = ["CASES", "INITIAL_ANGLES", "SMD_PARAMETERS", "Case", "get_case"]
