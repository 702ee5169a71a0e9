"""The problem files' schema machinery, over pydantic: value types with their checks, the
strict configuration every section shares, and validation errors turned into ProblemError
naming the field (and, for YAML text, its line).

Each dynamics declares its sections as pydantic dataclasses or models with these types; the
JSON Schema (`orbit-opt problems --schema`), the reference page docs/problem-files.md and
the error messages all come from those declarations.
"""
from __future__ import annotations

import dataclasses
import functools
import json
from typing import Annotated, Any

from pydantic import AfterValidator, ConfigDict, Field, Strict, TypeAdapter, ValidationError

from orbit_opt.errors import ProblemError

# Every section refuses unknown keys (a misspelt key is an error, never silently ignored);
# the docstring under each field is its description in the schema and the docs.
SECTION = ConfigDict(extra="forbid", allow_inf_nan=False, use_attribute_docstrings=True)

# A number given as a number (a bool or a string is refused), finite.
Finite = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Positive = Annotated[Finite, Field(gt=0)]
NonNegative = Annotated[Finite, Field(ge=0)]
Int = Annotated[int, Strict()]
Bool = Annotated[bool, Strict()]
# A problem's name: it is also a file name and a ROS string, so a plain word.
Name = Annotated[str, Strict(), Field(min_length=1, max_length=100,
                                      pattern=r"^[A-Za-z0-9_.-]+$")]


def _ordered(b):
    if not b[0] <= b[1]:
        raise ValueError(f"lower {b[0]} must not exceed upper {b[1]}")
    return b


def _strictly_ordered(b):
    if not b[0] < b[1]:
        raise ValueError(f"lower {b[0]} must be < upper {b[1]}")
    return b


# [lower, upper] with lower <= upper (a fixed value is lower == upper).
Interval = Annotated[tuple[Finite, Finite], AfterValidator(_ordered)]
# [lower, upper] with lower < upper (a search box).
Box = Annotated[tuple[Finite, Finite], AfterValidator(_strictly_ordered)]


def _field_parts(loc) -> tuple:
    """A pydantic error location without the tags pydantic adds for unions and function
    validators: only the keys and indices a user writes."""
    return tuple(p for p in loc if isinstance(p, int) or (
        isinstance(p, str) and not p.startswith(("function-", "tagged-union")) and "[" not in p))


def path_of(loc) -> str:
    """A pydantic error location as the dotted path users write: ("nodes", 1, "body") ->
    "nodes[1].body"."""
    out = ""
    for part in _field_parts(loc):
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


def _message(err: dict) -> str:
    kind, msg = err.get("type", ""), err.get("msg", "")
    if kind in ("extra_forbidden", "unexpected_keyword_argument"):
        return "unknown field"
    if kind in ("missing", "missing_argument", "missing_keyword_only_argument"):
        return "missing field"
    if kind == "finite_number":
        return f"must be finite, got {err.get('input')!r}"
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    if kind not in ("value_error", "assertion_error") and "input" in err \
            and not isinstance(err["input"], (dict, list)):
        msg += f", got {err['input']!r}"
    return msg


class FieldError(ProblemError):
    """A ProblemError that knows its field's path in the problem (`path`, a tuple of keys and
    indices), so a file loader can add the line it stands on."""

    def __init__(self, message: str, path: tuple = ()):
        super().__init__(message)
        self.path = tuple(path)


def validate(target, data, where: tuple = ()):
    """`data` validated as `target` (a pydantic dataclass, model or type).

    Parameters
    ----------
    target : type
        What to build.
    data : Any
        Plain data (a problem file's parsed dict, or a part of it).
    where : tuple, optional
        The path of `data` inside the problem, prefixed to the error's field.

    Returns
    -------
    object
        The validated instance.

    Raises
    ------
    FieldError
        For the first invalid field: "<dotted path>: <what is wrong>", with .path set.
    """
    try:
        return TypeAdapter(target).validate_python(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(where) + _field_parts(err["loc"])
        inner = (err.get("ctx") or {}).get("error")
        if isinstance(inner, FieldError):
            # a check spanning fields (a validator, __post_init__) names its field below the
            # failing section: ("nodes", 1) + ("rp_bounds_km",) -> "nodes[1].rp_bounds_km"
            loc += inner.path
            raise FieldError(f"{path_of(loc) or 'problem'}: {_detail(inner)}", loc) from None
        raise FieldError(f"{path_of(loc) or 'problem'}: {_message(err)}", loc) from None


def _detail(exc: FieldError) -> str:
    """exc's message without its own leading "<path>: "."""
    text, lead = str(exc), path_of(exc.path)
    return text[len(lead) + 2:] if lead and text.startswith(lead + ": ") else text


def checked(where: str = ""):
    """Class decorator for a pydantic dataclass: direct construction (cls(...),
    dataclasses.replace) raises FieldError naming the field, under `where`, instead of
    pydantic's ValidationError (validation from plain data goes through validate())."""
    def wrap(cls):
        init = cls.__init__
        names = [f.name for f in dataclasses.fields(cls)]
        prefix = (where,) if where else ()

        @functools.wraps(init)
        def __init__(self, *args, **kwargs):
            try:
                init(self, *args, **kwargs)
            except ValidationError:
                validate(cls, {**dict(zip(names, args)), **kwargs}, prefix)
                raise
        cls.__init__ = __init__
        return cls
    return wrap


def json_schema(target) -> dict:
    """The JSON Schema of `target` (a pydantic dataclass, model or type), as pydantic writes
    it for validation input."""
    return TypeAdapter(target).json_schema()


# ---- problem file text ----------------------------------------------------------------------
def parse_text(text: str, fmt: str) -> tuple[Any, Any]:
    """A problem file's text as plain data, with a function that finds a field's line.

    Parameters
    ----------
    text : str
        The file's content.
    fmt : str
        "yaml" or "json" (YAML 1.1 reads JSON too).

    Returns
    -------
    data : Any
        The parsed content.
    line_of : callable
        line_of(path) -> the 1-based line of the field at `path` (a tuple of keys and indices,
        FieldError.path), or of its nearest parent that exists; None for JSON.

    Raises
    ------
    ProblemError
        When the text does not parse, with the line and column the parser names.
    """
    if fmt == "json":
        try:
            return json.loads(text), (lambda path: None)
        except json.JSONDecodeError as exc:
            raise ProblemError(f"problem: invalid JSON at line {exc.lineno}, column "
                               f"{exc.colno}: {exc.msg}") from None
    import yaml  # only problem files need it
    loader = _yaml_loader(yaml)
    try:
        root = yaml.compose(text, Loader=loader)
        data = yaml.load(text, Loader=loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ProblemError(f"problem: invalid YAML{where}: "
                           f"{getattr(exc, 'problem', None) or exc}") from None

    def line_of(path):
        node, line = root, (root.start_mark.line + 1 if root is not None else None)
        for part in path:
            nxt = None
            if isinstance(node, yaml.MappingNode):
                for k, v in node.value:
                    if k.value == part:
                        nxt, line = v, k.start_mark.line + 1
                        break
            elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) \
                    and 0 <= part < len(node.value):
                nxt = node.value[part]
                line = nxt.start_mark.line + 1
            if nxt is None:
                break
            node = nxt
        return line
    return data, line_of


def _yaml_loader(yaml):
    """PyYAML's safe loader, reading numbers as YAML 1.2 does: PyYAML (YAML 1.1) takes 1e11
    or 1.3e11, without a sign in the exponent, for text, which a GM written that way is not."""
    class Loader(yaml.SafeLoader):
        pass
    import re
    Loader.yaml_implicit_resolvers = {k: list(v) for k, v in
                                      yaml.SafeLoader.yaml_implicit_resolvers.items()}
    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
        list("-+0123456789."))
    return Loader


def with_line(exc: ProblemError, line_of) -> ProblemError:
    """exc with " (line N)" added when it knows its field and the file its line."""
    line = line_of(exc.path) if isinstance(exc, FieldError) else None
    if line is None:
        return exc
    return FieldError(f"{exc} (line {line})", exc.path)


def to_yaml(doc: dict, header: str = "") -> str:
    """A problem document as YAML for people to edit: keys in field order, lists of numbers
    on one line ([lower, upper]), `header` as leading comment lines.

    Parameters
    ----------
    doc : dict
        Plain data (registry.problem_document).
    header : str, optional
        Text put first, each line as a "# " comment.

    Returns
    -------
    str
        YAML that parse_text reads back to doc.
    """
    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    def short_list(dumper, data):
        flow = all(not isinstance(x, (dict, list)) for x in data) or all(
            isinstance(x, list) and all(not isinstance(y, (dict, list)) for y in x)
            for x in data)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)
    Dumper.add_representer(list, short_list)
    body = yaml.dump(doc, Dumper=Dumper, sort_keys=False, width=100, allow_unicode=True)
    lead = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    return lead + body
