"""mkdocs hooks: generate the reference pages from the code, so they cannot drift.

- ``reference/grasp-file.md`` from the pydantic model :class:`synergrasp.io.grasp_schema.GraspFile`
  (its JSON schema: field types, defaults, bounds and descriptions);
- ``reference/cli.md`` from the argparse parser of :mod:`synergrasp.cli.app`.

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
    items = _bounds(prop.get("items", {})) if isinstance(prop.get("items"), dict) else ""
    if items:
        out.append(f"each {items}")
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
        try:
            if d == type(d)():
                return "all defaults"
        except Exception:  # a model with required fields
            pass
        return f"`{json.dumps(d.model_dump(by_alias=True, exclude_defaults=True))}`"
    if isinstance(d, float) and math.isinf(d):
        return "`inf`"
    text = json.dumps(d)
    return f"`{text}`" if len(text) < 60 else "identity"


def model_reference(module, root: str, title: str, kind: str) -> str:
    """A file-format reference page (Markdown) from the pydantic model ``module.root``.

    The intro is the module docstring's first line and its first ``::`` literal block (the
    example file); then one table per TOML table, found by following the schema's references.
    """
    schema = getattr(module, root).model_json_schema()
    defs = schema.get("$defs", {})
    doc = module.__doc__ or ""
    lines = [
        f"# {title}",
        "",
        "!!! note",
        f"    This page is generated from the pydantic model `{module.__name__}.{root}`",
        "    when the documentation is built; it cannot drift from the code.",
        "",
        f"A {kind} is TOML. SI units throughout: m, N, rad, N/m, N·m/rad; points and vectors in",
        "the palm frame P. Unknown fields are errors (a misspelt field never goes unnoticed).",
        "",
        doc.strip().splitlines()[0] if doc.strip() else "",
        "",
    ]
    example = _literal_block(doc)
    if example:
        lines += ["An example:", "", "```toml", *example, "```", ""]
    queue: list[tuple[str, dict, str]] = [("top level", schema, root)]
    seen = set()
    while queue:
        where, model, name = queue.pop(0)
        if name in seen:
            continue
        seen.add(name)
        cls = getattr(module, name)
        cdoc = (cls.__doc__ or "").strip()
        lines += [f"## `{where}`" if where != "top level" else "## Top level", ""]
        if cdoc and not cdoc.startswith(f"{name}("):
            lines += [cdoc.splitlines()[0], ""]
        lines += [
            f"Model: `{module.__name__}.{name}`.",
            "",
            "| field | type | default | bounds | description |",
            "|---|---|---|---|---|",
        ]
        fields = {info.alias or fname: info for fname, info in cls.model_fields.items()}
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
        f"A {kind} that does not validate gives one line naming the file and the field; see",
        "[Errors](errors.md).",
        "",
    ]
    return "\n".join(lines)


def grasp_file_reference() -> str:
    """The grasp-file reference page from ``synergrasp.io.grasp_schema.GraspFile``."""
    from synergrasp.io import grasp_schema

    return model_reference(grasp_schema, "GraspFile", "Grasp-file reference", "grasp file")


#: Where the sweep-file model lives (on the ``sweep`` branch until it is merged).
SWEEP_MODULE, SWEEP_MODEL = "synergrasp.io.sweep_file", "SweepFile"


def sweep_file_reference() -> str:
    """The sweep-file reference page from ``synergrasp.io.sweep_file.SweepFile`` if it exists."""
    import importlib
    import importlib.util

    try:
        found = importlib.util.find_spec(SWEEP_MODULE) is not None
    except ModuleNotFoundError:
        found = False
    if found:
        module = importlib.import_module(SWEEP_MODULE)
        return model_reference(module, SWEEP_MODEL, "Sweep-file reference", "sweep file")
    return "\n".join(
        [
            "# Sweep-file reference",
            "",
            '!!! warning "TODO (for the lead): the sweep-file model is not in this build"',
            f"    This page is generated from `{SWEEP_MODULE}.{SWEEP_MODEL}` (the `sweep` branch)",
            "    as soon as that module is importable; until then there is nothing to document.",
            "",
        ]
    )


def _literal_block(doc: str) -> list[str]:
    """The first reStructuredText ``::`` literal block of a docstring, dedented."""
    import textwrap

    if "::\n" not in doc:
        return []
    rest = doc.split("::\n", 1)[1].splitlines()
    block = []
    for ln in rest[1:] if rest and not rest[0].strip() else rest:
        if ln.strip() and not ln.startswith("    "):
            break
        block.append(ln)
    return textwrap.dedent("\n".join(block)).strip("\n").splitlines()


def cli_reference() -> str:
    """The command-line reference page (Markdown) from the argparse parser."""
    import argparse

    from synergrasp.cli import app as cli

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "96"
    try:
        parser = cli.build_parser()
        lines = [
            "# Command-line reference",
            "",
            "!!! note",
            "    This page is generated from the argparse parser of `synergrasp.cli.app` when the",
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
    "reference/sweep-file.md": sweep_file_reference,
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
