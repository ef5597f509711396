"""Scenario files in: YAML loaded safely, checked against a schema and the model, into a :class:`Scenario`.

* :mod:`.loader`: :func:`load_scenario`, :func:`scenario_from_dict`;
* :mod:`.schema`: the pydantic schema of a scenario file;
* :mod:`.checks`: checks that need the model (names, sites, limits), every problem reported at once;
* :mod:`.yamlread`: YAML read with bounded nesting and expanded size (alias bombs);
* :mod:`.magnitudes`: implausible magnitudes, refused before any check computes with them.
"""

from equipoise.scenario.loader import Scenario, load_scenario, scenario_from_dict

__all__ = ["Scenario", "load_scenario", "scenario_from_dict"]
