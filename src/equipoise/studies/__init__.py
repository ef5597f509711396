"""Studies: solves run against the monolithic reference, with error tables and figures."""

from equipoise.studies.driven import (DEFAULT_DTS, PRIMARY_SOLVERS, SECONDARY_SOLVERS, StudyResult, error_rows, fit_orders,
                     study_primary, study_secondary, write_study)

__all__ = ["DEFAULT_DTS", "PRIMARY_SOLVERS", "SECONDARY_SOLVERS", "StudyResult", "error_rows", "fit_orders",
           "study_primary", "study_secondary", "write_study"]
