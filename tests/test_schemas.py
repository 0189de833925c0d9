"""The workflow's config schemas as YAML text: no description cut short (an unquoted comma
in a ``{...}`` flow mapping ends the string and turns the rest into a key of the schema)."""

import re
from pathlib import Path

import pytest
import yaml

SCHEMAS = sorted((Path(__file__).resolve().parents[1] / "workflow" / "schemas").glob("*.yaml"))

#: the JSON-schema keywords the schemas use; any other key of a schema object is a stray
KEYWORDS = {"$schema", "$ref", "description", "type", "default", "enum", "pattern",
            "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "minLength",
            "minProperties", "minItems", "maxItems", "items", "properties", "patternProperties",
            "additionalProperties", "required", "uniqueItems"}


def _schema_objects(node, path="#"):
    """Every schema object under ``node`` (a schema), with its path."""
    yield path, node
    for key in ("properties", "patternProperties"):
        for name, sub in (node.get(key) or {}).items():
            yield from _schema_objects(sub, f"{path}/{key}/{name}")
    for key in ("items", "additionalProperties"):
        if isinstance(node.get(key), dict):
            yield from _schema_objects(node[key], f"{path}/{key}")


@pytest.mark.parametrize("path", SCHEMAS, ids=[p.name for p in SCHEMAS])
def test_every_description_is_whole(path):
    schema = yaml.safe_load(path.read_text())
    for where, obj in _schema_objects(schema):
        stray = set(obj) - KEYWORDS
        assert not stray, f"{path.name} {where}: {stray} (a description cut at a comma?)"
        if "description" in obj:
            d = obj["description"]
            assert isinstance(d, str) and d.rstrip().endswith((".", ".)")), \
                f"{path.name} {where}: description {d!r} ends short"


@pytest.mark.parametrize("path", SCHEMAS, ids=[p.name for p in SCHEMAS])
def test_every_description_is_quoted(path):
    """In the text itself, so that no reader (or tool) can end one at a comma or a colon."""
    for n, line in enumerate(path.read_text().splitlines(), 1):
        for m in re.finditer(r"\bdescription: *(\S)", line):
            assert m.group(1) in "\"'", f"{path.name}:{n}: unquoted description"
