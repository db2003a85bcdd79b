"""Verification of TRAL solutions: every printed number comes with evidence.

==========================  =====================================================================
certificates                proven bounds on F − min F for the V-step, U-step and Eq. (3) (docs/mathematics.md §7)
exact                       Eq. (4) in exact rational arithmetic on float data: the referee of the certificates
kkt                         per-modality KKT residuals and Newton displacements of the V-step
decrease                    increases of F along a solver's history (Theorem 1's first claim)
crosscheck                  several solvers on one problem: convex steps must agree, full runs compared
convexity                   Hessian eigenvalue and midpoint witnesses against convexity of F (§3)
partial                     certificate that each block of (V, U) is optimal given the other
study                       gap-versus-iteration/time data (CSV) and its figure
suite                       ``run_suite``: all of the above on one problem, as a table / JSON
==========================  =====================================================================
"""

from .certificates import (
    CertificateReport,
    UStepCertifier,
    VStepCertifier,
    certify_representation,
    certify_u_step,
    certify_v_step,
)
from .convexity import ConvexityReport, convexity_probe, scalar_counterexample
from .crosscheck import CrossCheckReport, crosscheck_solvers, crosscheck_v_step
from .decrease import DecreaseReport, objective_decrease
from .kkt import KKTReport, kkt_v_step
from .partial import PartialReport, certify_partial, certify_partial_problem
from .reports import Report
from .suite import SuiteReport, run_suite

__all__ = [
    "CertificateReport",
    "ConvexityReport",
    "CrossCheckReport",
    "DecreaseReport",
    "KKTReport",
    "PartialReport",
    "Report",
    "SuiteReport",
    "UStepCertifier",
    "VStepCertifier",
    "certify_partial",
    "certify_partial_problem",
    "certify_representation",
    "certify_u_step",
    "certify_v_step",
    "convexity_probe",
    "crosscheck_solvers",
    "crosscheck_v_step",
    "kkt_v_step",
    "objective_decrease",
    "run_suite",
    "scalar_counterexample",
]
