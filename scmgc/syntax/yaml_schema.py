"""A JSON Schema (draft-07, what yaml-language-server implements) of the YAML form of a spec
(:mod:`scmgc.syntax.yaml_form`), so that editors validate and complete YAML specs.

The schema knows the YAML structure: keys, which values are mappings, lists, names or numbers.
Expressions and properties are strings in the DSL's syntax; the schema cannot check them, the
front end does (``scmgc lsp`` on the file, or any command). ``scmgc schema`` prints it;
``editors/vscode/scmg.schema.json`` is the committed copy, which the VS Code extension ships and
the bundled YAML example's modeline names (a test keeps it equal to the command's output).

>>> schema = yaml_schema()
>>> sorted(schema["properties"]) == sorted(["scmg", *__import__("scmgc.syntax.yaml_form", fromlist=["x"]).HANDLERS])
True
"""

from __future__ import annotations

import json

SCHEMA_ID = "https://scmgc.invalid/scmg.schema.json"


def _s(description: str, **schema) -> dict:
    return {"description": description, **schema}


_EXPR = _s("an expression in the DSL's syntax, e.g. `r1.x = 0 & carrying(r1)`", type=["string", "number", "boolean"])
_NAME = {"type": "string", "pattern": "^[A-Za-z_][A-Za-z0-9_]*$"}
_NAMES = {"oneOf": [{"type": "array", "items": _NAME}, {"type": "string"}]}
_CELL = _s("a cell `[x, y]`", type="array", items=_EXPR, minItems=2, maxItems=2)


def _object(description: str, properties: dict, required: tuple[str, ...] = ()) -> dict:
    out = {"description": description, "type": "object", "properties": properties, "additionalProperties": False}
    if required:
        out["required"] = list(required)
    return out


def _list_of(item: dict, description: str) -> dict:
    return {"description": description, "type": "array", "items": item}


def _map_of(value: dict, description: str) -> dict:
    return {"description": description, "type": "object", "additionalProperties": value,
            "propertyNames": {"pattern": "^[A-Za-z_][A-Za-z0-9_]*$"}}


_VARIABLE = _object("a bounded variable: `range: lo..hi` or `type: bool`",
                    {"range": _s("`lo..hi`, e.g. `0..10`", type="string"), "type": {"enum": ["bool"]}, "init": _EXPR})

PROPERTIES: dict[str, dict] = {
    "scmg": _s("the spec's name", **_NAME),
    "targets": _s("model types to compile for", oneOf=[{"type": "array", "items": {"enum": ["csg", "mdp", "smg"]}},
                                                       {"type": "string"}]),
    "include": _s("files whose declarations are spliced in", oneOf=[{"type": "string"}, {"type": "array", "items": {"type": "string"}}]),
    "constants": _map_of({"oneOf": [_EXPR, {"type": "null"}, _object("a typed constant", {
        "type": {"enum": ["int", "double", "bool"]}, "value": _EXPR})]}, "constants: NAME: value"),
    "layout": _object("the warehouse grid", {
        "name": _NAME, "grid": _s("rware's characters: . corridor, x shelf, g goal, # wall", type="string"),
        "parametric": _map_of(_EXPR, "rware's parametric layout, e.g. {shelf_columns: 3, column_height: 8, shelf_rows: 1}")}),
    "zones": _map_of(_list_of({"oneOf": [_CELL, _object("a rectangle", {"from": _CELL, "to": _CELL}, ("from", "to"))]},
                              "cells and rectangles"), "named sets of cells"),
    "robots": _list_of(_object("a robot", {
        "name": _NAME, "at": _s("a cell, a zone name or `random`", oneOf=[_CELL, {"type": "string"}]),
        "facing": {"enum": ["up", "down", "left", "right"]}, "capacity": _EXPR}, ("name",)), "the robots"),
    "kinematics": _s("up/down/left/right/load/unload (absolute) or rware's (heading)", enum=["absolute", "heading"]),
    "players": _map_of(_NAMES, "coalitions: NAME: [robots]"),
    "shelves": _EXPR,
    "requests": {"oneOf": [_EXPR, _object("the request queue", {"size": _EXPR, "replacement": {"enum": ["uniform"]}}, ("size",))]},
    "costs": _list_of(_object("a cost C with its limit c", {
        "name": _NAME, "param": _NAME, "expr": _EXPR, "limit": _EXPR}, ("name", "limit")), "constraint costs"),
    "rewards": _list_of(_object("a reward", {
        "name": _NAME, "param": _NAME, "condition": _EXPR, "value": _EXPR, "scope": {"type": "string"}},
        ("name", "condition", "value")), "rewards"),
    "discount": _EXPR,
    "labels": _map_of(_EXPR, "labels: NAME: condition"),
    "formulas": _map_of(_EXPR, "formulas: NAME: expression"),
    "properties": _list_of(_object("an rPATL property", {
        "name": {"type": "string"}, "tag": {"enum": ["property", "safety", "functional"]},
        "formula": _s("rPATL, e.g. `<<p1, p2>> Pmax=? [F goal]`", type="string"),
        "expect": {"type": ["number", "boolean"]}}, ("formula",)), "properties to check"),
    "model": _object("what the verified model keeps and drops", {"keep": _NAMES, "drop": _NAMES}),
    "forbid": _list_of(_object("a forbid rule (refinement writes these)", {
        "robot": {"type": "string"}, "action": {"type": "string"}, "when": _EXPR, "comment": {"type": "string"}},
        ("robot", "action", "when")), "forbidden actions"),
    "train": _map_of({"type": "object"}, "training settings: `default` for every algorithm, then by algorithm"),
    "modules": _list_of(_object("a module (generic layer)", {
        "name": _NAME, "variables": _map_of(_VARIABLE, "variables"),
        "commands": _list_of(_s("`[action] guard -> updates;`", type="string"), "guarded commands"),
        "rename": _s("the module this one renames", **_NAME), "map": _map_of(_NAME, "old: new names")}, ("name",)),
        "modules"),
    "globals": _map_of(_VARIABLE, "global variables"),
    "init": _EXPR,
    "player_blocks": _map_of(_object("a player of the generic layer", {"modules": _NAMES, "actions": _NAMES}),
                             "players by modules and actions"),
    "reward_blocks": _map_of(_list_of(_s("`[action] guard : value;` or `guard : value;`", type="string"), "items"),
                             "reward structures"),
}


def yaml_schema() -> dict:
    return {"$schema": "http://json-schema.org/draft-07/schema#", "$id": SCHEMA_ID,
            "title": "scmg spec (YAML form)", "type": "object", "properties": PROPERTIES,
            "additionalProperties": False}


def schema_text() -> str:
    return json.dumps(yaml_schema(), indent=2) + "\n"
