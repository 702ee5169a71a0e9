"""docs/problem-files.md, written from the problem files' schema (registry.json_schema): every
field of every dynamics with its type, range, default and description, so the page cannot
drift from what the loader accepts (tests/core/views/test_problem_reference.py checks it).

  python -m orbit_opt.views.problem_reference > docs/problem-files.md
"""
from __future__ import annotations

import json

from orbit_opt import registry

TITLES = {"mee": "Earth-orbit transfers (paper 000's dynamics)",
          "two_body_cartesian": "Interplanetary chains (heliocentric two-body)",
          "cr3bp": "Earth-Moon CR3BP transfers"}

INTRO = """# Problem files

A problem file is YAML (JSON is read too) and names its `dynamics` first. Three exist:

| `dynamics` | what | chi, the parameters searched |
|---|---|---|
| `mee` | Earth-orbit transfers of paper 000 (equinoctial elements, costates) | initial costates, departure longitude, time of flight |
| `two_body_cartesian` | interplanetary chains: departure, flybys, rendezvous, gravity assists | departure epoch, times of flight, stays, pericentre radii |
| `cr3bp` | Earth-Moon transfers to halo orbits (from a halo, a circular orbit or a GTO) | time of flight, phases on the orbits, departure angles |

`orbit-opt problems --show NAME` prints any built-in problem as a file to start from;
`orbit-opt define FILE --check` validates one here; `orbit-opt request FILE` defines and
solves it. A field left out takes the default below. Units are in the field names
(`_km`, `_deg`, `_rad`, `_s`, `_days`, `_mjd2000` (TDB), `_kg`, `_n`); CR3BP times without a
unit are in the system's time unit TU (1 TU = 4.342 days), its angles in radians. Bounds are
`[lower, upper]`. A file is refused, with the field's path and its line, for an unknown key,
a value of the wrong type or out of range, an inverted or non-finite bound, or a body that
does not exist.

This page is generated from the schema itself (`python -m orbit_opt.views.problem_reference`);
`orbit-opt problems --schema DYNAMICS` prints the JSON Schema.
"""


def _resolve(node: dict, defs: dict) -> dict:
    while "$ref" in node:
        node = defs[node["$ref"].rsplit("/", 1)[-1]]
    return node


def _optional(node: dict, defs: dict) -> tuple[dict, bool]:
    """(the non-null alternative, whether null is allowed) of an anyOf [X, null]."""
    alts = node.get("anyOf")
    if alts and len(alts) == 2 and {"type": "null"} in alts:
        other = next(a for a in alts if a != {"type": "null"})
        return {**_resolve(other, defs), **{k: v for k, v in node.items() if k != "anyOf"}}, True
    return node, False


def _num(x) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _range(node: dict) -> str:
    parts = [f"{sym} {_num(node[key])}" for key, sym in (
        ("minimum", ">="), ("exclusiveMinimum", ">"), ("maximum", "<="),
        ("exclusiveMaximum", "<")) if key in node]
    if node.get("type") == "array" and "prefixItems" not in node:
        parts += [f"{sym} {node[key]} items" for key, sym in (("minItems", ">="),
                                                              ("maxItems", "<=")) if key in node]
    if "pattern" in node:
        parts.append(f"`{node['pattern']}`")
    return ", ".join(parts)


def _type(node: dict, defs: dict) -> str:
    if "const" in node:
        return f"`{json.dumps(node['const'])}`"
    if "enum" in node:
        return " | ".join(f"`{json.dumps(v)}`" for v in node["enum"])
    if "prefixItems" in node:
        return "[" + ", ".join(_type(_resolve(x, defs), defs) for x in node["prefixItems"]) + "]"
    t = node.get("type")
    if t == "array":
        item = _resolve(node.get("items", {}), defs)
        return f"list of {_type(item, defs)}"
    if t == "object" and _map_values(node) is not None:
        return f"map name -> {_type(_resolve(_map_values(node), defs), defs)}"
    return {"number": "number", "integer": "integer", "string": "text", "boolean": "true/false",
            "object": "section"}.get(t, "any")


def _map_values(node: dict) -> dict | None:
    """The schema of a mapping's values (name -> value), or None for a plain section."""
    if isinstance(node.get("additionalProperties"), dict):
        return node["additionalProperties"]
    pattern = node.get("patternProperties")
    return next(iter(pattern.values())) if pattern else None


def _default(node: dict) -> str:
    if "default" not in node:
        return "**required**"
    return f"`{json.dumps(node['default'])}`"


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _rows(node: dict, defs: dict, path: str, out: list, variants: list):
    """Append (path, type, default, range, description) rows for node's fields."""
    node = _resolve(node, defs)
    props = node.get("properties")
    if not props:
        return
    needed = set(node.get("required", ()))
    for name, sub in props.items():
        full = f"{path}.{name}" if path else name
        desc = sub.get("description", "")
        sub, nullable = _optional(_resolve(sub, defs), defs)
        sub = {**sub, **({"default": props[name]["default"]} if "default" in props[name] else {})}
        if name not in needed and "default" not in sub:
            sub["default"] = None
        if "oneOf" in sub or ("anyOf" in sub and not nullable):
            variants.append((full, sub.get("oneOf") or sub.get("anyOf"), desc))
            out.append((full, "one of the variants below", _default(sub), "", desc))
            continue
        inner = _resolve(sub.get("items", {}), defs) if sub.get("type") == "array" else None
        addl = _map_values(sub)
        addl = _resolve(addl, defs) if addl is not None else None
        if sub.get("properties"):
            out.append((full, "section", "" if name in needed else "(defaults below)", "",
                        desc or sub.get("description", "")))
            _rows(sub, defs, full, out, variants)
        elif inner and inner.get("properties"):
            out.append((full, "list of sections", _default(sub), _range(sub), desc))
            _rows(inner, defs, f"{full}[]", out, variants)
        elif addl and addl.get("properties"):
            out.append((full, "map name -> section", _default(sub), "", desc))
            _rows(addl, defs, f"{full}.<name>", out, variants)
        else:
            typ = _type(sub, defs) + (" or null" if nullable else "")
            out.append((full, typ, _default(sub), _range(sub), desc))


def _table(rows: list) -> list:
    lines = ["| field | type | default | range | meaning |", "|---|---|---|---|---|"]
    for path, typ, default, rng, desc in rows:
        lines.append(f"| `{path}` | {_cell(typ)} | {_cell(default)} | {_cell(rng)} | "
                     f"{_cell(desc)} |")
    return lines


def _section(node: dict, defs: dict, path: str = "") -> list:
    rows, variants = [], []
    _rows(node, defs, path, rows, variants)
    lines = _table(rows)
    for where, alts, _ in variants:
        for alt in alts:
            alt = _resolve(alt, defs)
            tag = next((v.get("const") for v in alt.get("properties", {}).values()
                        if "const" in v), alt.get("title", ""))
            lines += ["", f"#### `{where}` = {alt.get('title', tag)}"
                          + (f" (`type: {tag}`)" if tag else ""), ""]
            if alt.get("description"):
                lines += [_cell(alt["description"]), ""]
            lines += _section(alt, defs, where)
    return lines


def page() -> str:
    """The whole reference page, Markdown."""
    out = [INTRO]
    for dyn in registry.LOADERS:
        s = registry.json_schema(dyn)
        defs = s.get("$defs", {})
        out += [f"## `dynamics: {dyn}`: {TITLES.get(dyn, dyn)}", ""]
        if s.get("description"):
            out += [_cell(s["description"]), ""]
        out += _section(s, defs) + [""]
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    print(page(), end="")
