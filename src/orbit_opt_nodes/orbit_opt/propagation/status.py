"""Why a propagation stopped, for every propagator (equinoctial, its batch lanes, Cartesian).
The codes are carried in EvaluationResults.status, so their values never change."""
from __future__ import annotations

import enum


class Status(enum.IntEnum):
    """Per-propagation status codes; codes 1-3 apply to paper 000's MEE system only."""
    OK = 0
    LAMBDA7F_NONNEGATIVE = 1   # eq. (19) violated
    MASS_FLOOR = 2             # propellant exhausted (x7 below the floor)
    P_FLOOR = 3                # semilatus rectum collapsed (p -> 0)
    TOO_MANY_SWITCHES = 4
    STEP_BUDGET = 5
    NON_FINITE = 6
    INVALID_INPUT = 7
