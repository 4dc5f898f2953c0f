"""Fuzzing with Hypothesis (issue 10): random valid grasps through the model invariants, and
random mutations of grasp and sweep files through the loaders and every command.

Every command either succeeds (exit 0, or 1 for a solver failure reported as a result) with no
NaN or infinity in its output, or refuses the input with exit 2 and exactly one error line on
stderr; never a traceback. Example counts and ``deadline=None`` keep the run time modest and
stable on a loaded machine; ``derandomize=True`` makes CI reproducible.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import shutil
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pytest
import tomli_w
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from synergrasp import SynergraspError, efficient_internal_forces, force_closure, optimize_forces
from synergrasp.cli.app import main
from synergrasp.io.sweep_file import load_sweep
from synergrasp.model.random import random_grasp, random_hand

ROOT = Path(__file__).resolve().parents[1]
GRASPS = sorted((ROOT / "examples" / "grasps").glob("*.toml"))
#: ``SYNERGRASP_FUZZ_SCALE=20`` (say) runs 20 times the examples, with fresh random draws.
SCALE = int(os.environ.get("SYNERGRASP_FUZZ_SCALE", "1"))
FUZZ = settings(
    deadline=None,
    derandomize=SCALE == 1,
    database=None,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.function_scoped_fixture,
        HealthCheck.data_too_large,
    ],
)

# ---- random valid grasps through the model invariants --------------------------------------


@settings(FUZZ, max_examples=60 * SCALE)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_contacts=st.integers(1, 5),
    coupled=st.booleans(),
    soft=st.lists(
        st.sampled_from(["hard_finger", "soft_finger", "frictionless"]), min_size=5, max_size=5
    ),
)
def test_random_grasps_keep_the_model_invariants(seed, n_contacts, coupled, soft):
    rng = np.random.default_rng(seed)
    hand = random_hand(rng, n_fingers=max(2, min(n_contacts, 4)), coupled=coupled)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a random normal may point away from the centre
        g = random_grasp(rng, hand, n_contacts, soft[:n_contacts])
    c, n = g.c, g.n
    assert g.G.shape == (6, c) and g.J.shape == (c, n)
    # K symmetric positive definite and K^-1 = C_s + J C_q J^T (6)-(7)
    K = g.K
    np.testing.assert_allclose(K, K.T, atol=1e-9 * np.abs(K).max())
    assert np.linalg.eigvalsh(K)[0] > 0
    np.testing.assert_allclose(
        np.linalg.inv(K), g.C_s_matrix + g.J @ g.C_q_matrix @ g.J.T, rtol=1e-7, atol=1e-12
    )
    s = int(rng.integers(1, n + 1))
    m = g.internal_forces(first=s)
    r = m.ranks()
    assert (
        r["h"] == c - r["rank_G"] and r["e_s"] <= min(r["e"], s) and r["e_s"] + r["p_s"] == r["h"]
    )
    assert m.rank_bounds()["holds"]
    scale = max(1.0, float(np.abs(m.G).max()))
    for B in (m.A, m.E, m.E_s, m.P_s):  # internal: in null(G), orthonormal columns
        assert np.abs(m.G @ B).max(initial=0.0) <= 1e-8 * scale
        np.testing.assert_allclose(B.T @ B, np.eye(B.shape[1]), atol=1e-8)
    # the efficient algorithm (19)-(22) spans the same subspace as (11)-(18)
    eb = efficient_internal_forces(m.G, m.J, m.K, m.S)
    assert eb.E_s.shape[1] == m.e_s
    if m.e_s:
        P = m.E_s @ m.E_s.T
        np.testing.assert_allclose(P @ eb.E_s, eb.E_s, atol=1e-6)
    # closure and the optimisation answer with a status and finite numbers
    fc = force_closure(g, first=s)
    assert fc.status is not None and (fc.margin is None or math.isfinite(fc.margin))
    opt = optimize_forces(g, first=s)
    if opt.f is not None:
        assert np.all(np.isfinite(opt.f)) and math.isfinite(opt.value)
        assert (
            np.abs(m.G @ opt.f).max(initial=0.0)
            <= 1e-6 * max(1.0, float(np.abs(opt.f).max())) * scale
        )


# ---- mutations of grasp and sweep files -----------------------------------------------------

_leaf = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e4, 1e4),
    st.integers(-(10**6), 10**6),
    st.sampled_from([0, 1, -1, 0.0, 1e-300, 1e300, 7, 16, 3.14159]),
    st.text(alphabet="abcdxyz_1 ", max_size=6),
    st.sampled_from(
        [
            "thumb",
            "index",
            "paradigmatic",
            "santello",
            "identity",
            "soft_finger",
            "explicit",
            "f2",
            "eta2",
            "all",
            "first",
            "size",
            "modified",
        ]
    ),
    st.booleans(),
)
_value = st.one_of(
    _leaf,
    st.lists(_leaf, max_size=4),
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    st.lists(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4), min_size=4, max_size=4),
    st.dictionaries(st.sampled_from(["x", "finger", "link", "point"]), _leaf, max_size=2),
)


_FACTORS = st.sampled_from([-1.0, 0.0, 1e-9, 1e-3, 0.5, 0.99, 1.01, 2.0, 10.0, 1e3, 1e9])


def _paths(doc, prefix=()):
    """Every key path into the document (tables, arrays and leaves)."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc)
    for k, v in items:
        out.append((*prefix, k))
        if isinstance(v, dict | list):
            out.extend(_paths(v, (*prefix, k)))
    return out


def _numeric(v) -> bool:
    return (isinstance(v, int | float) and not isinstance(v, bool)) or (
        isinstance(v, list) and bool(v) and all(type(x) is float for x in v)
    )


def _mutate(data, doc: dict, n: int) -> dict:
    """``doc`` with ``n`` random edits: scale a number (or a vector) by a factor, replace a value
    by one of any type, delete a key or an item, add an unknown or a misplaced key."""
    doc = copy.deepcopy(doc)
    for _ in range(n):
        op = data.draw(st.sampled_from(["scale"] * 5 + ["replace", "replace", "delete", "add"]))
        paths = _paths(doc)
        if op == "scale":
            paths = [p for p in paths if _numeric(_at(doc, p))] or paths
        path = data.draw(st.sampled_from(paths)) if paths else ()
        parent = _at(doc, path[:-1])
        key = path[-1] if path else None
        leaf = parent[key] if path else None
        if op == "scale" and _numeric(leaf) and not isinstance(leaf, list):
            parent[key] = leaf * data.draw(_FACTORS) + data.draw(st.sampled_from([0, 0, 1, -1]))
        elif op == "scale" and _numeric(leaf):
            parent[key] = [v * data.draw(_FACTORS) for v in leaf]
        elif op in ("replace", "scale") and path:
            parent[key] = data.draw(_value)
        elif op == "delete" and path:
            del parent[key]
        else:
            target = leaf if isinstance(leaf, dict | list) else doc
            if isinstance(target, dict):
                target[data.draw(st.sampled_from(["extra", "mu", "link", "values", "k"]))] = (
                    data.draw(_value)
                )
            else:
                target.append(data.draw(_value))
    return doc


def _at(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def _finite_json(obj, where="") -> None:
    """No NaN or infinity in a JSON document (numbers, or the strings to_jsonable writes),
    except the documented ``f_max = inf`` (no bound)."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            _finite_json(v, f"{where}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            _finite_json(v, f"{where}[{i}]")
    elif isinstance(obj, float):
        assert math.isfinite(obj), where
    elif isinstance(obj, str) and obj in ("nan", "inf", "-inf"):
        assert obj == "inf" and where.endswith("f_max"), f"{where} = {obj}"


def _check_run(argv, capsys, fuzzing: bool = True) -> tuple[int, str]:
    with warnings.catch_warnings(record=True) as shown:  # what main shows besides its lines
        warnings.simplefilter("always")
        code = main(argv)
    out = capsys.readouterr()
    assert [str(w.message) for w in shown] == [], argv
    if fuzzing:
        event(f"{argv[0]} exit {code}")
    assert "Traceback" not in out.err, out.err
    assert code in (0, 1, 2), (argv, code, out.err)
    lines = out.err.splitlines()
    if code == 2:
        errors = [ln for ln in lines if ln.startswith("synergrasp: error: ")]
        assert len(errors) == 1 and lines[-1] == errors[0], out.err
        assert all(ln.startswith("synergrasp: warning: ") for ln in lines[:-1]), out.err
    else:
        assert all(ln.startswith("synergrasp: warning: ") for ln in lines), out.err
    return code, out.out


def _write_toml(path: Path, doc: dict) -> bool:
    try:
        path.write_text(tomli_w.dumps(doc), "utf-8")
    except (TypeError, ValueError):  # not representable in TOML (e.g. a mixed nested value)
        return False
    return True


_COMMANDS = st.sampled_from(["analyze", "closure", "optimize"])
_EXTRA = st.one_of(
    st.just([]),
    st.tuples(st.just("--synergies"), st.integers(-2, 18).map(str)).map(list),
    st.tuples(st.just("--subset"), st.sampled_from(["1,3", "0", "2,2", "16", "x", "1,,2"])).map(
        list
    ),
    st.tuples(
        st.sampled_from(["--mu", "--f-min", "--f-max", "--mu-t"]),
        st.sampled_from(["0", "-1", "nan", "inf", "0.3", "1e9", "6"]),
    ).map(list),
    st.tuples(st.just("--cost"), st.sampled_from(["f2", "finf", "tau2", "eta2", "barrier"])).map(
        list
    ),
)


@settings(FUZZ, max_examples=120 * SCALE)
@given(
    data=st.data(), base=st.sampled_from(GRASPS), n=st.integers(1, 3), cmd=_COMMANDS, extra=_EXTRA
)
def test_mutated_grasp_files_through_every_command(tmp_path, capsys, data, base, n, cmd, extra):
    doc = _mutate(data, tomllib.loads(base.read_text("utf-8")), n)
    path = tmp_path / "g.toml"
    assume(_write_toml(path, doc))
    if "synergies" in doc and isinstance(doc["synergies"], dict) and "csv" in doc["synergies"]:
        (tmp_path / "syn.csv").write_text("1,0\n0,1\n")
    if cmd != "optimize" and extra[:1] == ["--cost"]:
        extra = []
    if cmd == "analyze" and extra[:1] and extra[0] not in ("--synergies", "--subset"):
        extra = []
    code, out = _check_run([cmd, "--json", *extra, str(path)], capsys)
    if code != 2:
        _finite_json(json.loads(out))


_SWEEP = """
name = "fuzz"
grasp = "grasp.toml"
chunk_size = 1000
[subsets]
mode = "size"
k = [1, 2]
from = [1, 2, 3, 4, 5, 6]
[axes]
mu = [0.5, 1.0]
f_min = [0.1]
costs = ["f2", "eta2"]
"""


@settings(FUZZ, max_examples=40 * SCALE)
@given(data=st.data(), base=st.sampled_from(GRASPS[1:]), n=st.integers(1, 2))
def test_mutated_sweep_files_through_the_sweep_command(tmp_path_factory, capsys, data, base, n):
    tmp = tmp_path_factory.mktemp("sweep")
    shutil.copy(base, tmp / "grasp.toml")
    doc = _mutate(data, tomllib.loads(_SWEEP), n)
    path = tmp / "s.toml"
    assume(_write_toml(path, doc))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            size = load_sweep(path).n_problems
    except SynergraspError:
        size = 0
    assume(size <= 3000)  # keep each example quick; the command's refusal path runs regardless
    code, out = _check_run(["sweep", str(path), "--out", str(tmp / "out"), "--no-progress"], capsys)
    if code != 0:
        return
    assert not re.search(r"\b(nan|inf)\b", out.split("\n", 2)[-1]), out
    table = ds.dataset(tmp / "out").to_table()
    assert table.num_rows == size
    for name in ("margin", "value"):
        col = table[name]
        assert not pc.any(pc.is_nan(col)).as_py() and not pc.any(pc.is_inf(col)).as_py(), name
    f = pc.list_flatten(table["f"])
    assert not pc.any(pc.invert(pc.is_finite(f))).as_py()
    solved = pc.is_in(table["gfo"], value_set=pyarrow_strings(["optimal", "inaccurate"]))
    assert pc.all(pc.equal(solved, pc.is_valid(table["value"]))).as_py()


def pyarrow_strings(values):
    import pyarrow as pa

    return pa.array(values)


@pytest.mark.parametrize("base", GRASPS, ids=lambda p: p.name)
def test_unmutated_files_pass_the_fuzz_checks(tmp_path, capsys, base):
    """The checks above accept the shipped examples (so a failure is the mutation's doing)."""
    for cmd in ("analyze", "closure", "optimize"):
        code, out = _check_run([cmd, "--json", str(base)], capsys, fuzzing=False)
        assert code == 0
        _finite_json(json.loads(out))


def test_huge_entries_are_refused_without_overflow_warnings():
    """Found by the fuzzer: a frame of huge entries overflowed R^T R (a RuntimeWarning on
    stderr besides the error line), and a huge normal's norm overflowed to inf, so that it
    became the zero vector."""
    from synergrasp.checks import check_rotation, check_unit_vector
    from synergrasp.errors import InputError

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"max\|R\^T R - I\| = inf"):
            check_rotation(1e200 * np.eye(3), "frame")
        n = check_unit_vector([1e300, 1e300, 0.0])
    np.testing.assert_allclose(n, [np.sqrt(0.5), np.sqrt(0.5), 0.0], rtol=1e-15)
    np.testing.assert_allclose(check_unit_vector([0.0, 3.0, 4.0]), [0.0, 0.6, 0.8], rtol=1e-15)
