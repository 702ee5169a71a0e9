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
import math
from dataclasses import MISSING, asdict, dataclass, fields

from orbit_opt.errors import ProblemError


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
        if isinstance(old, list) and old and isinstance(old[0], (list, dict)):
            return json.loads(text)   # nested: give JSON, e.g. [[200, 500]]
        if isinstance(old, list):
            parts = [p for p in text.strip("[]").split(",") if p.strip()]
            if old and isinstance(old[0], bool):
                return [p.strip().lower() in ("1", "true", "yes") for p in parts]
            return [float(p) for p in parts]
        return text
    except ValueError:   # json.JSONDecodeError is one
        raise ProblemError(f"override {key!r}: cannot parse {text!r} as {type(old).__name__}")

def build(cls, data, where: str, nested: dict | None = None):
    """cls(**data) with every field checked: unknown or missing fields are errors naming
    them; nested maps a field name to the dataclass its mapping builds.

    Parameters
    ----------
    cls : type
        A dataclass.
    data : dict
        Its fields as plain data.
    where : str
        The dotted path of data in the problem, prefixed to every error ("" at the top).
    nested : dict, optional
        Field name -> dataclass, for fields whose mapping is built recursively.

    Returns
    -------
    object
        The cls instance (values not checked beyond the dataclass' own __post_init__).

    Raises
    ------
    ProblemError
        When data is not a mapping, or has unknown or missing fields.
    """
    if not isinstance(data, dict):
        raise ProblemError(f"{where}: expected a mapping, got {type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ProblemError(f"{where}: unknown field(s) {', '.join(unknown)}")
    kwargs = {}
    for name, f in known.items():
        if name not in data:
            continue
        v = data[name]
        sub = (nested or {}).get(name)
        kwargs[name] = build(sub, v, f"{where}.{name}" if where else name) if sub else v
    missing = [f.name for f in fields(cls) if f.name not in kwargs
               and f.default is MISSING and f.default_factory is MISSING]
    if missing:
        raise ProblemError(f"{where or 'problem'}: missing field(s) {', '.join(missing)}")
    return cls(**kwargs)

def number(value, field_name: str, *, positive=False, nonneg=False) -> float:
    """A finite number as float, checked for sign; bools are refused.

    Parameters
    ----------
    value : int | float
        The value to check.
    field_name : str
        Its dotted path, named in the error.
    positive : bool, optional
        Require value > 0.
    nonneg : bool, optional
        Require value >= 0.

    Returns
    -------
    float
        float(value).

    Raises
    ------
    ProblemError
        When value is not an int or float (or is a bool), not finite, or of the wrong sign.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProblemError(f"{field_name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ProblemError(f"{field_name}: must be finite, got {v}")
    if positive and v <= 0:
        raise ProblemError(f"{field_name}: must be > 0, got {v}")
    if nonneg and v < 0:
        raise ProblemError(f"{field_name}: must be >= 0, got {v}")
    return v

def check_ints(settings, section: str, specs) -> None:
    """Each (field, lo, hi) of a settings dataclass must be an integer (not a bool) in range.

    Parameters
    ----------
    settings : object
        A settings dataclass instance (e.g. SearchSettings).
    section : str
        Its section name in the problem, prefixed to the error (e.g. "search").
    specs : iterable of (str, int, int)
        (field name, lowest, highest allowed value), inclusive.

    Raises
    ------
    ProblemError
        For the first field that is not an integer in [lo, hi].
    """
    for name, lo, hi in specs:
        v = getattr(settings, name)
        if not (isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi):
            raise ProblemError(f"{section}.{name}: must be an integer in [{lo}, {hi}], got {v!r}")

@dataclass
class SearchSettings:
    """The global first stage of method=multistep: DE over chi, each row judged by the
    energy-optimal m_f (a cheap model: one Newton solve from zero costates; on Earth-Mars its
    ranking agrees with the fuel-optimal m_f, Spearman 0.905, and ranks the best point first),
    then the full route on the `candidates` best distinct rows.

    Parameters
    ----------
    population : int, optional
        DE population size (5-2000, check_search).
    generations : int, optional
        DE generations after the initial population (0-100000).
    f : float, optional
        DE mutation factor F, in (0, 2].
    cr : float, optional
        DE crossover probability CR, in [0, 1].
    seed : int, optional
        Seed of the DE's generator (0 to 2^31 - 1).
    candidates : int, optional
        Distinct best rows that get the full route (1-100).
    """
    population: int = 16
    generations: int = 8
    f: float = 0.8
    cr: float = 0.7
    seed: int = 1
    candidates: int = 2


def envelope_from_dict(cls, settings_cls, data, validate):
    """A paper 001 problem (name, definition, description, method, search, dynamics) from its
    dict: unknown and missing fields named, `search` built as settings_cls, then validate(p).

    Parameters
    ----------
    cls : type
        The problem dataclass (TwoBodyProblem or CR3BPProblem).
    settings_cls : type
        Its SearchSettings subclass; an absent "search" gives its defaults.
    data : dict
        The problem as plain data: name, definition and optionally description, method,
        search, dynamics.
    validate : callable
        validate(problem) -> None, raising ProblemError on any invalid field.

    Returns
    -------
    object
        The validated cls instance.

    Raises
    ------
    ProblemError
        When data is not a mapping, has unknown fields, lacks "name" or "definition", or fails
        validate.
    """
    if not isinstance(data, dict):
        raise ProblemError("problem: expected a mapping")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ProblemError(f"problem: unknown field(s) {', '.join(unknown)}")
    d = dict(data)
    d["search"] = build(settings_cls, d.get("search", {}), "search")
    for k in ("name", "definition"):
        if k not in d:
            raise ProblemError(f"problem: missing field {k}")
    p = cls(**d)
    validate(p)
    return p


def check_search(s: SearchSettings, ints=()) -> None:
    """The DE settings every SearchSettings has (population, generations, seed, candidates,
    f, cr), plus ints: more (name, low, high) integer fields of a subclass.

    Parameters
    ----------
    s : SearchSettings
        The settings to check (any subclass).
    ints : iterable of (str, int, int), optional
        More integer fields of the subclass, as check_ints' specs.

    Raises
    ------
    ProblemError
        For the first field out of range, in this order: population 5-2000, generations
        0-100000, seed 0 to 2^31 - 1, candidates 1-100, the `ints`, f in (0, 2], cr in [0, 1].
    """
    check_ints(s, "search", (("population", 5, 2000), ("generations", 0, 100000),
                             ("seed", 0, 2**31 - 1), ("candidates", 1, 100)) + tuple(ints))
    if not 0.0 < number(s.f, "search.f") <= 2.0:
        raise ProblemError(f"search.f: must be in (0, 2], got {s.f}")
    if not 0.0 <= number(s.cr, "search.cr") <= 1.0:
        raise ProblemError(f"search.cr: must be in [0, 1], got {s.cr}")


@dataclass
class DefinitionProblem:
    """A problem that travels as a definition dict (paper 001's dynamics): its name, the
    definition (its dynamics package's dict, as a problem file gives it), a description and
    the method. Each dynamics' subclass adds `search` (its SearchSettings) and `dynamics`.

    Parameters
    ----------
    name : str
        The problem's name.
    definition : dict
        The dynamics package's definition dict.
    description : str, optional
        Free text.
    method : str, optional
        How to solve it ("auto" or "multistep").
    """
    name: str
    definition: dict
    description: str = ""
    method: str = "auto"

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


def check_envelope(p, dynamics: str, methods: tuple, what: str) -> None:
    """The checks every DefinitionProblem shares: its dynamics name, its method among
    `methods`, and a definition that is a mapping (`what` it should describe, for the error).

    Raises
    ------
    ProblemError
        Naming `dynamics`, `method` or `definition`.
    """
    if p.dynamics != dynamics:
        raise ProblemError(f"dynamics: expected {dynamics!r}, got {p.dynamics!r}")
    if p.method not in methods:
        raise ProblemError(f"method: {p.method!r} is not a method for {dynamics} problems; "
                           f"expected one of {', '.join(methods)}")
    if not isinstance(p.definition, dict):
        raise ProblemError(f"definition: expected a mapping ({what})")
