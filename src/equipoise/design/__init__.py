"""Designing the equipment on a prediction (see docs/design.md).

* :mod:`.parameters`: named equipment parameters (mass, stiffness, damping, spring rest, mount position) as symbols;
* :mod:`.formulation`: the prediction's NLP with those symbols, fixed-design and co-design;
* :mod:`.sensitivity` and :mod:`.api`: sensitivities of the optimum (``design_sensitivities``);
* :mod:`.codesign`: equipment and motion optimised together (``codesign``);
* :mod:`.pareto`: ε-constraint trade-off fronts (``pareto_front``);
* :mod:`.simulation`: forward sensitivities of a monolithic simulation (``simulation_sensitivities``);
* :mod:`.spec` and :mod:`.study`: design files and the ``equipoise design`` study.
"""
