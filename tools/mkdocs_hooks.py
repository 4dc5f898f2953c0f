"""mkdocs hooks: generate the reference pages from the code, so they cannot drift.

- ``reference/grasp-file.md`` from the pydantic model :class:`synergrasp.grasp_file.GraspFile`
  (its JSON schema: field types, defaults, bounds and descriptions);
- ``reference/cli.md`` from the argparse parser of :mod:`synergrasp.cli`.

The pages are added to the build as generated files; nothing is written into ``docs/``.
Run ``python tools/mkdocs_hooks.py OUT_DIR`` to write them to a directory instead.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

_SRC = Path(__file__).resolve().parents[1] / "src"
if str(_SRC) not in sys.path:
    sys.path.insert(0, str(_SRC))


def _type_of(prop: dict, defs: dict) -> str:
    if "$ref" in prop:
        return "table"
    if "anyOf" in prop:
        kinds = [_type_of(p, defs) for p in prop["anyOf"] if p.get("type") != "null"]
        return " or ".join(dict.fromkeys(kinds))
    if "enum" in prop:
        return "one of " + ", ".join(f"`{v!r}`".replace("'", '"') for v in prop["enum"])
    if "const" in prop:
        return f'`"{prop["const"]}"`'
    t = prop.get("type")
    if t == "array":
        items = prop.get("items", {})
        inner = _type_of(items, defs) if items else "value"
        n = ""
        if "minItems" in prop and prop.get("minItems") == prop.get("maxItems"):
            n = f"{prop['minItems']} × "
        elif "minItems" in prop:
            n = f"≥ {prop['minItems']} × "
        if "$ref" in items:
            return f"array of tables ({n.strip(' ×') or 'any number'})"
        return f"array ({n}{inner})"
    if t == "object":
        add = prop.get("additionalProperties", {})
        return f"table of {_type_of(add, defs)}" if add else "table"
    return {"number": "number", "integer": "integer", "string": "string", "boolean": "bool"}.get(
        t, str(t)
    )


def _bounds(prop: dict) -> str:
    out = []
    for key, sym in (
        ("exclusiveMinimum", ">"),
        ("minimum", "≥"),
        ("exclusiveMaximum", "<"),
        ("maximum", "≤"),
    ):
        if key in prop:
            out.append(f"{sym} {prop[key]}")
    for p in prop.get("anyOf", []):
        b = _bounds(p)
        if b:
            out.append(b)
    return ", ".join(out)


def _default(info) -> str:
    """The default of a pydantic field, as the reader would write it in TOML."""
    import json
    import math

    from pydantic import BaseModel

    if info.is_required():
        return "**required**"
    d = info.get_default(call_default_factory=True)
    if d is None:
        return "not set"
    if isinstance(d, BaseModel):
        return "all defaults"
    if isinstance(d, float) and math.isinf(d):
        return "`inf`"
    text = json.dumps(d)
    return f"`{text}`" if len(text) < 60 else "identity"


def grasp_file_reference() -> str:
    """The grasp-file reference page (Markdown) from ``GraspFile.model_json_schema()``."""
    from synergrasp import grasp_file

    schema = grasp_file.GraspFile.model_json_schema()
    defs = schema.get("$defs", {})
    lines = [
        "# Grasp-file reference",
        "",
        "!!! note",
        "    This page is generated from the pydantic model `synergrasp.grasp_file.GraspFile`",
        "    when the documentation is built; it cannot drift from the code.",
        "",
        "A grasp file is TOML. SI units throughout: m, N, rad, N/m, N·m/rad; points and vectors in",
        "the palm frame P. Unknown fields are errors (a misspelt field never goes unnoticed).",
        "",
        (grasp_file.__doc__ or "").split("A minimal file::")[0].strip().splitlines()[0],
        "",
        "A minimal file:",
        "",
        "```toml",
        *_minimal_example(grasp_file.__doc__ or ""),
        "```",
        "",
    ]
    queue: list[tuple[str, dict, str]] = [("top level", schema, "GraspFile")]
    seen = set()
    while queue:
        where, model, name = queue.pop(0)
        if name in seen:
            continue
        seen.add(name)
        doc = (getattr(grasp_file, name).__doc__ or "").strip()
        lines += [f"## `{where}`" if where != "top level" else "## Top level", ""]
        if doc and not doc.startswith(f"{name}("):
            lines += [doc.splitlines()[0], ""]
        lines += [
            f"Model: `synergrasp.grasp_file.{name}`.",
            "",
            "| field | type | default | bounds | description |",
            "|---|---|---|---|---|",
        ]
        fields = getattr(grasp_file, name).model_fields
        for fname, prop in model.get("properties", {}).items():
            ref = prop.get("$ref") or prop.get("items", {}).get("$ref")
            for alt in prop.get("anyOf", []):
                ref = ref or alt.get("$ref") or alt.get("items", {}).get("$ref")
            desc = prop.get("description", "").replace("|", "\\|").replace("\n", " ")
            if ref:
                sub = ref.split("/")[-1]
                is_array = prop.get("type") == "array" or any(
                    a.get("type") == "array" for a in prop.get("anyOf", [])
                )
                prefix = "" if where == "top level" else where.strip("[]") + "."
                table = f"[[{prefix}{fname}]]" if is_array else f"[{prefix}{fname}]"
                queue.append((table, defs[sub], sub))
                anchor = table.strip("[]").replace(".", "")
                desc = (desc + " " if desc else "") + f"See [`{table}`](#{anchor})."
            row = (
                f"| `{fname}` | {_type_of(prop, defs)} | {_default(fields[fname])} | "
                f"{_bounds(prop)} | {desc} |"
            )
            lines.append(row)
        lines.append("")
    lines += [
        "## Errors",
        "",
        "A file that does not validate gives one line naming the file and the field, for example",
        "`grasp.toml: forces.mu: expected a number > 0.0, got -1.0`; see [Errors](errors.md).",
        "",
    ]
    return "\n".join(lines)


def _minimal_example(doc: str) -> list[str]:
    block = doc.split("A minimal file::", 1)[1].split("Errors name", 1)[0]
    return [ln[4:] if ln.startswith("    ") else ln for ln in block.strip("\n").splitlines()]


def cli_reference() -> str:
    """The command-line reference page (Markdown) from the argparse parser."""
    import argparse

    from synergrasp import cli

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "96"
    try:
        parser = cli.build_parser()
        lines = [
            "# Command-line reference",
            "",
            "!!! note",
            "    This page is generated from the argparse parser of `synergrasp.cli` when the",
            "    documentation is built.",
            "",
            "Every error is one line on stderr and exit code 2; `synergrasp --debug COMMAND ...`",
            "shows the traceback instead.",
            "",
            "## synergrasp",
            "",
            "```text",
            parser.format_help().rstrip(),
            "```",
            "",
        ]
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    lines += [f"## synergrasp {name}", "", "```text", sub.format_help().rstrip()]
                    lines += ["```", ""]
        return "\n".join(lines)
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


GENERATED = {
    "reference/grasp-file.md": grasp_file_reference,
    "reference/cli.md": cli_reference,
}


def on_files(files, config):
    from mkdocs.structure.files import File

    for uri, make in GENERATED.items():
        existing = files.get_file_from_path(uri)
        if existing is not None:
            files.remove(existing)
        files.append(File.generated(config, uri, content=make()))
    return files


if __name__ == "__main__":  # pragma: no cover
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "generated-docs")
    for uri, make in GENERATED.items():
        p = out / uri
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(make())
        print(p)
