"""The ``closure`` and ``optimize`` commands: output, JSON, exit codes, one-line errors."""

import json

import numpy as np
import pytest

from synergrasp.cli.app import main
from synergrasp.forces.closure import force_closure
from synergrasp.forces.optimize import optimize_forces
from synergrasp.io.grasp_file import builtin_grasp_path, load_grasp

SPHERE = str(builtin_grasp_path("precision_sphere"))
POWER = str(builtin_grasp_path("power_six_contacts"))


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_closure_json_matches_the_library(capsys):
    out = _json(capsys, ["closure", SPHERE, "--synergies", "2", "--json"])
    ref = force_closure(load_grasp(SPHERE), first=2)
    assert out["status"] == "force_closure" and out["margin"] == pytest.approx(ref.margin)
    assert out["synergies"] == {"first": 2, "subset": None}
    assert len(out["contacts"]) == 3 and len(out["contacts"][0]["f_palm"]) == 3


def test_closure_text_and_not_force_closure_status(capsys):
    assert main(["closure", POWER, "--synergies", "3"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("grasp power_six_contacts: not force closure")
    out = _json(capsys, ["closure", POWER, "--subset", "1,2", "--json"])
    assert out["status"] == "not_force_closure" and out["margin"] < 0


@pytest.mark.parametrize("cost", ["f2", "finf", "tau2", "eta2"])
def test_optimize_json_matches_the_library(capsys, cost):
    out = _json(capsys, ["optimize", SPHERE, "--cost", cost, "--synergies", "3", "--json"])
    ref = optimize_forces(load_grasp(SPHERE), cost, first=3)
    assert out["status"] == "optimal" and out["cost"] == cost
    assert out["value"] == pytest.approx(ref.value, rel=1e-9)
    f = np.concatenate([c["f_contact"] for c in out["contacts"]])
    np.testing.assert_allclose(f, ref.f, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose([c["f_palm"] for c in out["contacts"]], ref.f_palm, atol=1e-12)
    assert set(out["diagnostics"]) >= {"cone_violation", "normal_margin", "dual_f_min"}
    assert len(out["delta_sigma"]) == 3


def test_optimize_barrier_json_and_text(capsys):
    out = _json(capsys, ["optimize", POWER, "--cost", "barrier", "--eps", "1e-5", "--json"])
    assert out["status"] == "optimal" and out["eps"] == 1e-5
    assert out["quality"] == pytest.approx(1 / out["V"])
    d = out["diagnostics"]
    assert d["V_f"] + d["V_m"] + d["V_M"] == pytest.approx(out["V"])
    assert len(d["theta"]) == 6 and d["Theta"] == pytest.approx(sum(d["theta"]))
    assert main(["optimize", POWER, "--cost", "barrier"]) == 0
    assert "quality 1/V" in capsys.readouterr().out


def test_overrides_change_the_problem(capsys):
    a = _json(capsys, ["optimize", SPHERE, "--json", "--f-min", "0.2"])
    b = _json(capsys, ["optimize", SPHERE, "--json"])
    assert a["value"] == pytest.approx(2 * b["value"], rel=1e-6)  # cones scale with f_min
    out = _json(capsys, ["optimize", SPHERE, "--cost", "f2", "--f-max", "0.1001", "--json"])
    assert out["status"] == "infeasible" and out["value"] is None and out["contacts"] is None


@pytest.mark.parametrize(
    "argv, message",
    [
        (["optimize", SPHERE, "--cost", "barrier"], "synergrasp: error: f_max: expected a finite"),
        (["optimize", SPHERE, "--cost", "l1"], "synergrasp: error: synergrasp optimize: argument"),
        (["optimize", SPHERE, "--mu", "-1"], "synergrasp: error: mu: expected a number > 0"),
        (["closure", SPHERE, "--subset", "1,x"], "synergrasp: error: --subset: expected"),
        (["closure", "missing.toml"], "synergrasp: error: "),
        (
            ["optimize", SPHERE, "--cost", "barrier", "--f-max", "30", "--eps", "-1"],
            "synergrasp: error: eps: expected a number > 0, got -1.0",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1 and "Traceback" not in err
