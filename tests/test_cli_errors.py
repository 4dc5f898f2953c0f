"""A corpus of broken grasp files, generated from valid ones and the schema: every field of
:class:`~synergrasp.io.grasp_file.GraspFile` missing (if required), of the wrong type, non-finite,
out of range, with unknown names; and malformed TOML. Each must give one readable line on stderr,
exit code 2 and no traceback; ``--debug`` must give the traceback."""

from __future__ import annotations

import copy
import math
import subprocess
import sys
import tomllib
import types
import typing
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from pydantic import BaseModel

from synergrasp.cli.app import main
from synergrasp.io.grasp_file import GraspFile

from ._object_docs import object_docs

ROOT = Path(__file__).resolve().parents[1]
GRASPS = ROOT / "examples" / "grasps"


def _base_docs() -> dict[str, dict]:
    """Valid documents that between them set every field of the schema."""
    sphere = tomllib.loads((GRASPS / "precision_sphere.toml").read_text())
    custom = tomllib.loads((GRASPS / "custom_three_finger.toml").read_text())
    explicit = copy.deepcopy(sphere)
    explicit["contacts"][0] = {
        "finger": "thumb",
        "link": 4,
        "placement": "explicit",
        "type": "soft_finger",
        "point": [-0.036, 0.046, -0.049],
        "normal": [0.27, 0.93, -0.26],
    }
    explicit["contacts"][1] = {
        "finger": "index",
        "link": 4,
        "point": [-0.035, 0.0956, -0.0584],
        "frame": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    }
    explicit["hand"]["thumb"] = "syngrasp"
    explicit["posture"] = {
        "base": "synergy_mean",
        "synergies": [0.1, -0.2],
        "adjust": {"IM": 0.05},
        "fit_note": "test",
    }
    explicit["object"]["name"] = "ball"
    explicit["stiffness"]["C_s"] = [[1e-3 if i == j else 0.0 for j in range(10)] for i in range(10)]
    explicit["stiffness"]["C_q"] = [[10.0 if i == j else 0.0 for j in range(15)] for i in range(15)]
    explicit["forces"].update(mu_t=0.5, f_max=30.0, tau_max=10.0)
    explicit["stiffness"]["k_z"] = 5.0  # compliant synergies (SynGrasp K_z)
    custom["hand"]["coupling"] = [[1.0 if i == j else 0.0 for j in range(9)] for i in range(9)]
    custom["synergies"] = {"csv": "syn.csv"}
    custom["hand"]["fingers"][0]["tip"] = [0.0, 0.0, 0.0]
    framed = copy.deepcopy(explicit)
    framed["contacts"][0], framed["contacts"][1] = explicit["contacts"][1], explicit["contacts"][0]
    model = tomllib.loads((GRASPS / "shadow_precision.toml").read_text())  # hand.file, hand.root
    custom["hand"]["link_radius"] = 0.008
    filed = copy.deepcopy(sphere)
    filed["synergies"] = {"file": "syn_mean.csv"}  # a synergy file with its mean posture
    filed["contacts"][0] = {"finger": "thumb", "link": 4, "placement": "fraction", "fraction": 0.6}
    return {
        "sphere": sphere,
        "custom": custom,
        "explicit": explicit,
        "framed": framed,
        "model": model,
        "filed": filed,
        **object_docs(),
    }


def _fields(model: type[BaseModel], prefix: tuple = ()):
    """(path, annotation, FieldInfo) for every field of the schema, recursively; a list of
    tables is entered at index 0."""
    for name, info in model.model_fields.items():
        path = (*prefix, name)
        yield path, info.annotation, info
        for inner in _models_in(info.annotation):
            sub = path + ((0,) if _is_list(info.annotation) else ())
            yield from _fields(inner, sub)


def _unwrap(ann):
    """Annotation without Optional / Annotated wrappers."""
    while True:
        origin = typing.get_origin(ann)
        if origin is typing.Annotated:
            ann = typing.get_args(ann)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(ann) if a is not type(None)]
            ann = args[0]
        else:
            return ann


def _is_list(ann) -> bool:
    return typing.get_origin(_unwrap(ann)) is list


def _models_in(ann):
    ann = _unwrap(ann)
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return [ann]
    if typing.get_origin(ann) is list:
        return _models_in(typing.get_args(ann)[0])
    return []


def _fixed_len(ann) -> bool:
    """True if the (outer) list annotation fixes its length."""
    while typing.get_origin(ann) in (typing.Union, types.UnionType):
        ann = next(a for a in typing.get_args(ann) if a is not type(None))
    if typing.get_origin(ann) is typing.Annotated:
        return any(getattr(m, "max_length", None) for m in typing.get_args(ann)[1:])
    return False


def _kind(ann) -> str:
    ann = _unwrap(ann)
    origin = typing.get_origin(ann)
    if origin is typing.Literal:
        return "literal"
    if origin is list:
        inner = _unwrap(typing.get_args(ann)[0])
        if _models_in(inner):
            return "tables"
        return "matrix" if typing.get_origin(inner) is list else "vector"
    if origin is dict:
        return "dict"
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return "table"
    return {float: "float", int: "int", str: "str", bool: "bool"}[ann]


def _get(doc, path):
    for p in path:
        doc = doc[p]
    return doc


def _locate(docs, path):
    """The first base document holding ``path``, or None."""
    for name, doc in docs.items():
        try:
            _get(doc, path)
            return name
        except (KeyError, IndexError, TypeError):
            continue
    return None


def _label(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _bounds(info):
    lo = None
    for m in info.metadata:
        for attr in ("gt", "ge"):
            if getattr(m, attr, None) is not None:
                lo = (attr, getattr(m, attr))
    return lo


def _mutations(docs):
    """(case id, base document name, path, new value or _DELETE, expected words)."""
    DELETE = object()
    cases = []
    for path, ann, info in _fields(GraspFile):
        base = _locate(docs, path)
        label = _label(path)
        if base is None:
            raise AssertionError(f"no base document sets {label}; extend _base_docs")
        kind = _kind(ann)
        if info.is_required():
            cases.append((f"{label}-missing", base, path, DELETE, ["required"]))
        wrong = {"str": 3, "table": 7}.get(kind, "oops")
        cases.append((f"{label}-wrong-type", base, path, wrong, ["expected"]))
        value = _get(docs[base], path)
        if kind == "float":
            cases.append((f"{label}-nan", base, path, math.nan, ["expected"]))
            # inf means "no limit" (f_max, tau_max) or "rigid" (k_z) there
            if label not in ("forces.f_max", "forces.tau_max", "stiffness.k_z"):
                cases.append((f"{label}-inf", base, path, math.inf, ["expected"]))
            b = _bounds(info)
            if b is not None:
                cases.append((f"{label}-out-of-range", base, path, b[1] - 1.0, ["expected"]))
        elif kind == "int":
            cases.append((f"{label}-float", base, path, 1.5, ["expected"]))
            b = _bounds(info)
            if b is not None:
                cases.append((f"{label}-out-of-range", base, path, b[1] - 1, ["expected"]))
            cases.append((f"{label}-too-large", base, path, 99, ["expected"]))
        elif kind == "literal":
            cases.append((f"{label}-unknown-name", base, path, "bogus", ["expected", "bogus"]))
        elif kind in ("vector", "matrix"):
            bad = copy.deepcopy(value)
            target = bad
            while isinstance(target[0], list):
                target = target[0]
            if isinstance(target[0], str):
                cases.append((f"{label}-non-text", base, path, [1.0] * len(value), ["expected"]))
                continue
            target[0] = math.nan
            cases.append((f"{label}-nan", base, path, bad, ["expected"]))
            fixed = any(getattr(m, "max_length", None) for m in info.metadata) or _fixed_len(ann)
            wrong_len = value[:-1] if fixed else value + [value[-1]] * (20 - len(value))
            cases.append((f"{label}-wrong-length", base, path, wrong_len, ["expected"]))
        elif kind == "dict":
            cases.append((f"{label}-unknown-name", base, path, {"XX": 0.1}, ["unknown", "XX"]))
            cases.append((f"{label}-nan", base, path, {"IM": math.nan}, ["expected"]))
        elif kind == "str" and path[-1] in ("finger", "csv", "file"):
            cases.append((f"{label}-unknown-name", base, path, "nosuch", ["nosuch"]))
        if kind in ("table", "tables"):
            target = value if kind == "table" else value[0]
            extra = copy.deepcopy(target)
            extra["colour"] = "red"
            cases.append(
                (f"{label}-unknown-field", base, path, extra if kind == "table" else [extra], [])
            )
    cases.append(("top-unknown-field", "sphere", ("colour",), "red", ["unknown", "colour"]))
    return cases, DELETE


def _cases():
    docs = _base_docs()
    cases, DELETE = _mutations(docs)
    out = []
    for cid, base, path, new, words in cases:
        doc = copy.deepcopy(docs[base])
        parent = _get(doc, path[:-1])
        if new is DELETE:
            del parent[path[-1]]
        else:
            if isinstance(parent, list) and path[-1] >= len(parent):
                continue
            parent[path[-1]] = new
        out.append(pytest.param(base, doc, path, words, id=cid))
    return out


def _write(tmp_path: Path, base: str, doc: dict) -> Path:
    p = tmp_path / "broken.toml"
    p.write_text(tomli_w.dumps(doc))
    if base == "filed":
        from synergrasp.io.synergy_file import save_synergy_file
        from synergrasp.model.synergies import SANTELLO_COORDINATES, santello_synergies

        syn = santello_synergies()
        save_synergy_file(tmp_path / "syn_mean.csv", syn.S, syn.q_mean, SANTELLO_COORDINATES)
    if base == "custom":
        # orthonormal columns (a rotation of the identity), so that no SynergyWarning joins the
        # one error line these tests expect
        Q = np.linalg.qr(np.random.default_rng(0).standard_normal((9, 9)))[0]
        (tmp_path / "syn.csv").write_text("\n".join(",".join(map(repr, r)) for r in Q.tolist()))
    return p


def _run(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def _check_one_line(code, err, path_words):
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("synergrasp: error: broken.toml: "), line
    assert "Traceback" not in line
    for junk in ("input_value", "pydantic", "For further information", "type=", "errors.pydantic"):
        assert junk not in line, line
    for w in path_words:
        assert w.lower() in line.lower(), (w, line)
    assert len(line) < 400, line
    return line


def test_corpus_is_complete():
    """Every field of the schema appears in the corpus (so a new field cannot be forgotten)."""
    ids = {p.id for p in _cases()}
    for path, _, _ in _fields(GraspFile):
        label = _label(path)
        assert any(i.startswith(label + "-") for i in ids), label
    assert len(ids) > 120


def test_base_documents_are_valid(tmp_path, capsys):
    from synergrasp.cli.app import COMMANDS

    # sweep reads a sweep file (its broken grasp files: tests/test_sweep.py); hand builds only
    # a grasp file's [hand] table (its errors: tests/test_hand_files.py); synergies a postures
    # CSV (tests/test_synergy_pca.py)
    reads_grasp = {c for c in COMMANDS if c not in ("reproduce", "sweep", "hand", "synergies")}
    assert reads_grasp == set(GRASP_COMMANDS), "a new command reads grasp files: add it"
    for base, doc in _base_docs().items():
        p = _write(tmp_path, base, doc)
        code, _out, err = _run(capsys, ["analyze", str(p)])
        assert code == 0, (base, err)


#: Every command that reads a grasp file, with the arguments it needs besides the file.
GRASP_COMMANDS = {
    "analyze": [],
    "closure": [],
    "optimize": ["--cost", "f2"],
    "view": ["--out", "page.html"],
    "plan": ["--object", "sphere:r=0.035", "--synergies", "2", "--budget", "1", "--out", "o"],
}


@pytest.mark.parametrize("command", GRASP_COMMANDS)
@pytest.mark.parametrize(("base", "doc", "path", "words"), _cases())
def test_broken_grasp_file(tmp_path, capsys, monkeypatch, command, base, doc, path, words):
    monkeypatch.chdir(tmp_path)
    p = _write(tmp_path, base, doc)
    code, out, err = _run(capsys, [command, str(p), *GRASP_COMMANDS[command]])
    field = _label(tuple(x for x in path if not isinstance(x, int)))
    line = _check_one_line(code, err, [*words])
    # the message names the field (or, for a wrong table, the table)
    assert field.split(".")[-1] in line or _label(path[:-1]).split(".")[-1] in line, line
    assert out == ""


MALFORMED = {
    "unclosed-table": "[hand\nbuiltin = 'paradigmatic'\n",
    "missing-equals": "[hand]\nbuiltin 'paradigmatic'\n",
    "unterminated-string": "[hand]\nbuiltin = 'paradigmatic\n",
    "duplicate-key": "name = 'a'\nname = 'b'\n",
    "bad-array": "[object]\ncentre = [0.0, 0.1,, 0.2]\n",
    "not-toml": "{'json': true}\n",
    "binary": "\x00\x01\x02 = 3\n",
}


@pytest.mark.parametrize("text", MALFORMED.values(), ids=MALFORMED.keys())
def test_malformed_toml(tmp_path, capsys, text):
    p = tmp_path / "broken.toml"
    p.write_text(text)
    code, _, err = _run(capsys, ["analyze", str(p)])
    line = _check_one_line(code, err, ["malformed TOML"])
    assert "line" in line or "end of document" in line, line
    assert "how to fix" not in line  # the position is the fix


def test_not_utf8(tmp_path, capsys):
    p = tmp_path / "broken.toml"
    p.write_bytes(b"name = '\xff\xfe'\n")
    code, _, err = _run(capsys, ["analyze", str(p)])
    line = _check_one_line(code, err, ["UTF-8"])
    assert line == (
        "synergrasp: error: broken.toml: cannot read the file: expected UTF-8 text, "
        "got byte 0xff at position 8; save the file as UTF-8"
    )


def test_missing_file(tmp_path, capsys):
    code, _, err = _run(capsys, ["analyze", str(tmp_path / "broken.toml")])
    assert code == 2
    assert err == f"synergrasp: error: {tmp_path / 'broken.toml'}: file not found\n"


def test_view_bad_arguments(tmp_path, capsys):
    grasp = str(GRASPS / "precision_sphere.toml")
    code, _, err = _run(capsys, ["view", grasp, "--out", str(tmp_path / "g.html"), "--cost", "f3"])
    assert code == 2 and len(err.splitlines()) == 1
    assert "invalid choice: 'f3'" in err
    code, _, err = _run(
        capsys,
        ["view", grasp, "--out", str(tmp_path / "g.html"), "--cost", "f2", "--synergies", "16"],
    )
    assert code == 2
    assert err == (
        "synergrasp: error: synergies: expected a number of synergies 1..15, got 16; "
        "the grasp has that many synergies\n"
    )


@pytest.mark.slow
def test_debug_shows_traceback(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[hand\n")
    env_py = [sys.executable, "-m", "synergrasp"]
    r = subprocess.run(
        [*env_py, "--debug", "analyze", str(p)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode != 0
    assert "Traceback (most recent call last)" in r.stderr
    assert "GraspFileError" in r.stderr
    r = subprocess.run([*env_py, "analyze", str(p)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert len(r.stderr.splitlines()) == 1 and "Traceback" not in r.stderr


EXACT = {
    "forces.mu-out-of-range": "forces.mu: expected a number > 0.0, got -1.0",
    "object.centre-nan": "object.centre: expected finite numbers, got nan at index [0]; remove NaN/inf",
    "contacts[0].link-too-large": "contacts[0].link: expected a link 1..4 of finger 'thumb', got 99",
    "hand.variant-unknown-name": "hand.variant: expected one of 'syngrasp20' or 'table3', got 'bogus'",
    "object-missing": "object: required field is missing; add it (see the grasp-file reference)",
    "forces.w_E-wrong-length": "forces.w_E: expected at least 6 items, got 5",
    "contacts[0].link-float": "contacts[0].link: expected a whole number, got 1.5",
}


@pytest.mark.parametrize("case", EXACT)
def test_exact_messages(tmp_path, capsys, case):
    (param,) = [p for p in _cases() if p.id == case]
    base, doc, _, _ = param.values
    code, _, err = _run(capsys, ["analyze", str(_write(tmp_path, base, doc))])
    assert code == 2
    assert err == f"synergrasp: error: broken.toml: {EXACT[case]}\n"


@pytest.mark.slow
def test_a_reader_that_goes_away_is_not_an_error():
    """``synergrasp analyze ... | head -c1``: stdout's reader closes before the output is written;
    the command exits 1 with nothing on stderr (not the one-line BrokenPipeError of exit 2)."""
    argv = [sys.executable, "-m", "synergrasp", "analyze", str(GRASPS / "precision_sphere.toml")]
    p = subprocess.Popen([*argv, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # the child has not imported synergrasp yet, let alone written
    err = p.stderr.read()
    assert p.wait(timeout=120) == 1
    assert err == b""
