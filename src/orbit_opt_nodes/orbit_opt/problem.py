"""What every problem shares, whatever its dynamics: overrides, the multistep search
settings, and the checks that build validated dataclasses from plain data.

Problems are dicts/JSON/YAML on disk and on the wire, validated on load: every error names
the offending field. Each dynamics defines its problem type in its own package
(equinoctial.problem, interplanetary.request, cr3bp.request); orbit_opt.registry loads any of
them by its "dynamics" key.
"""
from __future__ import annotations

import copy
import json
from dataclasses import asdict
from typing import Annotated, Literal

from pydantic import Field
from pydantic.dataclasses import dataclass

from orbit_opt.errors import ProblemError
from orbit_opt.schema import SECTION, FieldError, Finite, Int, Name, validate


def apply_overrides(d: dict, overrides: list[str]) -> dict:
    """"section.key=value" strings applied to a problem dict, each value parsed like the
    value it replaces; unknown keys are errors naming them.

    A bool takes 1/true/yes or 0/false/no, an int or float its number, a flat list
    comma-separated values (e.g. bounds.tf_s=20000,40000), a nested list JSON (e.g.
    [[200, 500]]); anything else stays a string.

    Parameters
    ----------
    d : dict
        The problem as plain data (Problem.to_dict() or a problem file's dict); not modified.
    overrides : list of str
        "dotted.key=value" items, applied in order.

    Returns
    -------
    dict
        A deep copy of d with the overrides applied (not validated: the caller's loader does
        that).

    Raises
    ------
    ProblemError
        For an item without "=", a key not already in d, or a value that does not parse as the
        type of the one it replaces.
    """
    d = copy.deepcopy(d)
    for item in overrides:
        if "=" not in item:
            raise ProblemError(f"override {item!r}: expected key=value")
        key, value = item.split("=", 1)
        path = key.strip().split(".")
        node = d
        for part in path[:-1]:
            if not isinstance(node, dict) or part not in node:
                raise ProblemError(f"override {key!r}: unknown field {part!r}")
            node = node[part]
        last = path[-1]
        if not isinstance(node, dict) or last not in node:
            raise ProblemError(f"override {key!r}: unknown field {last!r}")
        node[last] = _parse_like(node[last], value.strip(), key)
    return d

def _parse_like(old, text: str, key: str):
    try:
        if isinstance(old, bool):
            if text.lower() in ("1", "true", "yes"):
                return True
            if text.lower() in ("0", "false", "no"):
                return False
            raise ValueError(text)
        if isinstance(old, int):
            return int(text)
        if isinstance(old, float):
            return float(text)
        if isinstance(old, list) and (old and isinstance(old[0], (list, dict)) or
                                      text[1:].lstrip().startswith(("[", "{"))):
            return json.loads(text)   # nested: give JSON, e.g. [[200, 500]] or [{"a": 1}]
        if isinstance(old, list):
            parts = [p for p in text.strip("[]").split(",") if p.strip()]
            if old and isinstance(old[0], bool):
                return [p.strip().lower() in ("1", "true", "yes") for p in parts]
            return [float(p) for p in parts]
        return text
    except ValueError:   # json.JSONDecodeError is one
        raise ProblemError(f"override {key!r}: cannot parse {text!r} as {type(old).__name__}")

@dataclass(config=SECTION)
class SearchSettings:
    """The global first stage of method=multistep: DE over chi, each row judged by the
    energy-optimal m_f (a cheap model: one Newton solve from zero costates; on Earth-Mars its
    ranking agrees with the fuel-optimal m_f, Spearman 0.905, and ranks the best point first),
    then the full route on the `candidates` best distinct rows.
    """
    # descriptions as Field(description=...): subclasses inherit these, not docstrings
    population: Annotated[Int, Field(ge=5, le=2000, description="DE population size.")] = 16
    generations: Annotated[Int, Field(ge=0, le=100000, description=(
        "DE generations after the initial population."))] = 8
    f: Annotated[Finite, Field(gt=0, le=2, description="DE mutation factor F.")] = 0.8
    cr: Annotated[Finite, Field(ge=0, le=1, description="DE crossover probability CR.")] = 0.7
    seed: Annotated[Int, Field(ge=0, le=2**31 - 1, description="Seed of the DE's generator.")] = 1
    candidates: Annotated[Int, Field(ge=1, le=100, description=(
        "Distinct best rows that get the full route."))] = 2
    guesses: Annotated[list[dict[str, Finite]], Field(max_length=100, description=(
        "First guesses of chi, each a map of every chi name to its value (the route's "
        "units, e.g. MJD2000, days, km): they replace the first rows of the DE's initial "
        "population and take the first candidate places (when their energy-optimal "
        "transfer converges), so their routes run whatever the DE finds."))] = Field(default=[])


@dataclass(config=SECTION)
class DefinitionProblem:
    """A problem that travels as a definition dict (paper 001's dynamics): its name, the
    definition (its dynamics package's dict, as a problem file gives it), a description and
    the method. Each dynamics' subclass adds `search` (its SearchSettings) and `dynamics`,
    and validates the definition against its own schema (DEFINITION).
    """
    name: Annotated[Name, Field(description="The problem's name (letters, digits and - _ .).")]
    definition: Annotated[dict, Field(description="The transfer itself: the dynamics' "
                                                  "definition section.")]
    description: Annotated[str, Field(description="Free text.")] = ""
    method: Annotated[Literal["auto", "multistep"], Field(description=(
        "How to solve it: both are the multistep route (energy-optimal DE, smoothing, "
        "NLP)."))] = "auto"

    def to_dict(self) -> dict:
        """The problem as plain data (envelope_from_dict's input): a dict of every field, search
        as a dict."""
        return asdict(self)

    def to_json(self) -> str:
        """The problem as JSON with sorted keys (the cache key of kinds.ProblemCache).

        Returns
        -------
        str
            json.dumps(to_dict(), sort_keys=True).
        """
        return json.dumps(self.to_dict(), sort_keys=True)

    def evaluation_budget(self) -> tuple[int, int]:
        """(population, evaluations) of the global stage.

        Returns
        -------
        population : int
            Rows per DE generation.
        evaluations : int
            Rows of the whole DE stage: population (generations + 1).
        """
        s = self.search
        return s.population, s.population * (s.generations + 1)


def check_guesses(search, names, lower, upper) -> None:
    """search.guesses against chi: every name given, no other, each value within its bounds.

    Parameters
    ----------
    search : SearchSettings
        The settings whose guesses are checked.
    names : list of str
        chi's names (the route's chi_names).
    lower, upper : array-like
        chi's bounds, in names' order.

    Raises
    ------
    FieldError
        Naming search.guesses[k] or search.guesses[k].NAME.
    """
    if len(search.guesses) > search.population:
        raise FieldError(f"search.guesses: {len(search.guesses)} guesses for a DE population "
                         f"of {search.population} (search.population)", ("search", "guesses"))
    for k, g in enumerate(search.guesses):
        where = ("search", "guesses", k)
        missing, extra = [n for n in names if n not in g], sorted(set(g) - set(names))
        if missing or extra:
            raise FieldError(f"search.guesses[{k}]: " + "; ".join(
                ([f"missing {missing}"] if missing else []) +
                ([f"unknown {extra}"] if extra else [])) + f" (chi names: {list(names)})", where)
        for n, lo, hi in zip(names, lower, upper):
            if not lo <= g[n] <= hi:
                raise FieldError(f"search.guesses[{k}].{n}: {g[n]!r} is outside its bounds "
                                 f"[{lo!r}, {hi!r}]", where + (n,))


def definition_problem(cls, data, definition_of):
    """A DefinitionProblem subclass from plain data: the envelope checked by its schema, the
    definition by definition_of (the dynamics' loader, whose errors are put under
    "definition."); a definition without a name takes the problem's.

    Parameters
    ----------
    cls : type
        TwoBodyProblem or CR3BPProblem.
    data : dict
        The problem as plain data.
    definition_of : callable
        definition_of(definition dict) -> the built transfer; raises FieldError.

    Returns
    -------
    object
        The validated cls instance, its definition as given (with the name filled in).

    Raises
    ------
    FieldError
        For the first invalid field, its path from the problem's top.
    """
    if isinstance(data, dict) and isinstance(data.get("definition"), dict) \
            and "name" not in data["definition"] and isinstance(data.get("name"), str):
        data = {**data, "definition": {**data["definition"], "name": data["name"]}}
    p = validate(cls, data)
    try:
        built = definition_of(p.definition)
    except FieldError as exc:
        raise FieldError(f"definition.{exc}", ("definition",) + exc.path) from None
    except ProblemError as exc:
        raise FieldError(f"definition: {exc}", ("definition",)) from None
    if built.name != p.name:
        raise FieldError(f"definition.name: {built.name!r} differs from name {p.name!r}",
                         ("definition", "name"))
    return p
