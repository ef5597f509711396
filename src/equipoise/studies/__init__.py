"""Studies: solves run against the monolithic reference, with error tables and figures.

Every study writes ``errors.csv`` in the one schema of :mod:`equipoise.results.compare`
and fits orders with its :func:`~equipoise.results.compare.fit_orders`.
"""

from equipoise.studies.driven import (DEFAULT_DTS, PRIMARY_SOLVERS, SECONDARY_SOLVERS, StudyResult, study_primary,
                                      study_secondary, write_study)

__all__ = ["DEFAULT_DTS", "PRIMARY_SOLVERS", "SECONDARY_SOLVERS", "StudyResult", "study_primary", "study_secondary",
           "write_study"]
