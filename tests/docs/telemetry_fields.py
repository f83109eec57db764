#!/usr/bin/python3
"""Generate the telemetry field table of docs/protocols.md from the schema.

config/telemetry.schema.json is where the telemetry fields are kept: every
property has a description, ending in its unit in brackets ("[m]"). This
script writes them as one Markdown table between

    <!-- BEGIN GENERATED telemetry-fields -->
    <!-- END GENERATED telemetry-fields -->

in docs/protocols.md. Standard library only; run with /usr/bin/python3.

    /usr/bin/python3 tests/docs/telemetry_fields.py            # rewrite the table
    /usr/bin/python3 tests/docs/telemetry_fields.py --check    # exit 1 if it is stale

Exit status: 0 up to date (or rewritten), 1 stale (--check), 2 bad input.
"""

import argparse
import json
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BEGIN = "<!-- BEGIN GENERATED telemetry-fields -->"
END = "<!-- END GENERATED telemetry-fields -->"
UNIT = re.compile(r"\s*\[([^\[\]]+)\]\s*$")


class SchemaError(Exception):
    pass


def resolve(node, defs):
    """The node with a local "$ref" followed (its own keys win)."""
    ref = node.get("$ref")
    if ref is None:
        return node
    prefix = "#/$defs/"
    if not ref.startswith(prefix) or ref[len(prefix):] not in defs:
        raise SchemaError(f"unsupported $ref {ref!r}")
    merged = dict(resolve(defs[ref[len(prefix):]], defs))
    merged.update({k: v for k, v in node.items() if k != "$ref"})
    return merged


def code_list(values):
    return ", ".join(f"`{json.dumps(v)}`" for v in values)


def type_text(node, defs):
    node = resolve(node, defs)
    if "enum" in node:
        return "one of " + code_list(node["enum"])
    t = node.get("type")
    if "const" in node:
        return f"{t}, always `{json.dumps(node['const'])}`"
    if t == "array":
        items = resolve(node.get("items", {}), defs)
        unique = "unique " if node.get("uniqueItems") else ""
        if "enum" in items:
            return f"array of {unique}strings from " + code_list(items["enum"])
        return f"array of {unique}{type_text(items, defs)}"
    if t == "integer" and node.get("minimum") == 0:
        return "integer ≥ 0"
    if isinstance(t, list):
        return " or ".join(t)
    if t is None:
        raise SchemaError("a property without type or enum")
    return t


def split_unit(description):
    m = UNIT.search(description)
    if not m:
        return description.strip(), "–"
    return description[: m.start()].strip(), m.group(1)


def rows(properties, defs, prefix=""):
    for name, node in properties.items():
        path = prefix + name
        full = resolve(node, defs)
        description = node.get("description", full.get("description"))
        if not description:
            raise SchemaError(f"{path} has no description")
        meaning, unit = split_unit(description)
        if full.get("type") == "object" and "properties" in full:
            yield path, "object", unit, meaning
            yield from rows(full["properties"], defs, path + ".")
        else:
            yield path, type_text(node, defs), unit, meaning


def cell(text):
    return text.replace("|", "\\|").replace("\n", " ")


def table(schema):
    defs = schema.get("$defs", {})
    out = [
        f"Generated from `config/telemetry.schema.json` by `tests/docs/telemetry_fields.py`; "
        f"edit the schema's descriptions, then run `/usr/bin/python3 tests/docs/telemetry_fields.py`.",
        "",
        "| field | type | unit | meaning |",
        "|---|---|---|---|",
    ]
    for path, typ, unit, meaning in rows(schema["properties"], defs):
        out.append(f"| `{path}` | {cell(typ)} | {cell(unit)} | {cell(meaning)} |")
    return "\n".join(out) + "\n"


def splice(doc, generated, doc_name):
    begin = doc.find(BEGIN)
    end = doc.find(END)
    if begin < 0 or end < 0 or end < begin:
        raise SchemaError(f"{doc_name}: markers {BEGIN} ... {END} not found")
    return doc[: begin + len(BEGIN)] + "\n" + generated + doc[end:]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--schema", default=str(REPO / "config/telemetry.schema.json"))
    ap.add_argument("--doc", default=str(REPO / "docs/protocols.md"))
    ap.add_argument("--check", action="store_true", help="exit 1 when the table in --doc is not up to date")
    args = ap.parse_args(argv)
    try:
        schema = json.loads(Path(args.schema).read_text(encoding="utf-8"))
        doc = Path(args.doc).read_text(encoding="utf-8")
        new = splice(doc, table(schema), args.doc)
    except (OSError, ValueError, SchemaError, KeyError) as e:
        print(f"telemetry_fields: {e}", file=sys.stderr)
        return 2
    if args.check:
        if new != doc:
            print(f"telemetry_fields: the telemetry field table in {args.doc} is stale (it does not match "
                  f"{args.schema}); regenerate it with: /usr/bin/python3 tests/docs/telemetry_fields.py",
                  file=sys.stderr)
            return 1
        print(f"telemetry_fields: {args.doc} is up to date")
        return 0
    if new != doc:
        Path(args.doc).write_text(new, encoding="utf-8")
        print(f"telemetry_fields: wrote the table into {args.doc}")
    else:
        print(f"telemetry_fields: {args.doc} already up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
