"""The built-in problems of both papers, by name: each dynamics package lists its own
cases (equinoctial.cases, interplanetary.cases, cr3bp.cases); this module only gathers them.

Windows for paper 000's Table 6 thrust cases are not printed in the paper; ours bracket the
printed t_f by a factor of about 0.7-1.4 (see README).
"""
from __future__ import annotations

from orbit_opt.cr3bp import cases as cr3bp_cases
from orbit_opt.equinoctial import cases as equinoctial_cases
from orbit_opt.errors import ProblemError
from orbit_opt.interplanetary import cases as interplanetary_cases
from orbit_opt.registry import any_problem_from_dict

DEFAULT_PROBLEM = "paper000-global"


def _all_dicts() -> list[dict]:
    return (equinoctial_cases.catalogue_entries() + interplanetary_cases.catalogue_entries()
            + cr3bp_cases.catalogue_entries())


def builtin_names() -> list[str]:
    """The names of the built-in problems of both papers, in catalogue order.

    Returns
    -------
    list of str
        Paper 000's cases, then paper 001's two-body and CR3BP cases.
    """
    return [d["name"] for d in _all_dicts()]


def builtin(name: str):
    """The built-in problem `name` (any dynamics), validated.

    Parameters
    ----------
    name : str
        A name from builtin_names() (e.g. DEFAULT_PROBLEM, "paper000-global").

    Returns
    -------
    Problem | TwoBodyProblem | CR3BPProblem
        The problem, loaded by registry.any_problem_from_dict.

    Raises
    ------
    ProblemError
        For an unknown name; the message lists the known ones.
    """
    for d in _all_dicts():
        if d["name"] == name:
            return any_problem_from_dict(d)
    raise ProblemError(f"unknown problem {name!r}; known: {', '.join(builtin_names())}")


def builtin_all() -> list:
    """Every built-in problem, validated, in builtin_names() order.

    Returns
    -------
    list of Problem | TwoBodyProblem | CR3BPProblem
        One problem per catalogue entry.
    """
    return [any_problem_from_dict(d) for d in _all_dicts()]
