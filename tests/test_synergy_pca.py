"""Synergies from postures (PCA) and synergy files that carry their mean posture."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.linalg import subspace_angles

from synergrasp.cli.app import main
from synergrasp.errors import GraspFileError
from synergrasp.io.grasp_file import load_grasp
from synergrasp.io.synergy_file import load_synergy_file, save_synergy_file
from synergrasp.model.random import random_orthonormal
from synergrasp.model.synergies import SANTELLO_COORDINATES, santello_synergies
from synergrasp.model.synergy_pca import SynergyWarning, synergies_from_postures

from .conftest import EXAMPLES


def _planted(rng, N=600, n=15, k=3, noise=0.004):
    S_true = random_orthonormal(rng, n)[:, :k]
    q0 = rng.uniform(-0.5, 0.8, n)
    std = np.array([0.6, 0.35, 0.2])[:k]
    # activations with zero sample mean and uncorrelated sample (the planted synergies are then
    # the principal directions of the noiseless postures, each with variance std^2)
    A = rng.normal(size=(N, k))
    A = np.linalg.qr(A - A.mean(axis=0))[0] * std * np.sqrt(N - 1)
    Q = q0 + A @ S_true.T + rng.normal(scale=noise, size=(N, n))
    return Q, S_true, q0, std, noise


def test_pca_recovers_planted_synergies_and_mean():
    rng = np.random.default_rng(42)
    Q, S_true, q0, std, noise = _planted(rng)
    pca = synergies_from_postures(Q, 3)
    ang = np.degrees(subspace_angles(pca.S, S_true))
    assert ang.max() < 1.0
    for i in range(3):  # each synergy individually (distinct variances), up to sign
        assert np.degrees(np.arccos(min(1.0, abs(pca.S[:, i] @ S_true[:, i])))) < 1.0
    # the mean posture is the planted one to within 4 standard errors of the noise's mean
    se = noise / np.sqrt(Q.shape[0])
    assert np.max(np.abs(pca.q_mean - q0)) < 4 * se
    np.testing.assert_allclose(pca.S.T @ pca.S, np.eye(3), atol=1e-12)
    # explained variances: the planted ones within 15 %, and equal to the covariance's
    # eigenvalues (a second algorithm) to 1e-10
    np.testing.assert_allclose(pca.explained_variance, std**2, rtol=0.15)
    ev = np.sort(np.linalg.eigvalsh(np.cov(Q.T)))[::-1][:3]
    np.testing.assert_allclose(pca.explained_variance, ev, rtol=1e-10)
    assert pca.explained_ratio.sum() > 0.99


def test_weighted_pca_is_pca_of_rescaled_postures():
    rng = np.random.default_rng(7)
    Q, *_ = _planted(rng, N=200)
    w = rng.uniform(0.2, 3.0, Q.shape[1])
    pw = synergies_from_postures(Q, 3, weights=w)
    np.testing.assert_allclose(pw.S.T @ np.diag(w) @ pw.S, np.eye(3), atol=1e-12)
    plain = synergies_from_postures(Q * np.sqrt(w), 3)
    np.testing.assert_allclose(pw.S * np.sqrt(w)[:, None], plain.S, atol=1e-12)
    with pytest.raises(Exception, match=r"weights: expected positive joint weights"):
        synergies_from_postures(Q, 3, weights=-w)
    with pytest.raises(Exception, match=r"k: expected a number of synergies 1\.\.15"):
        synergies_from_postures(Q, 16)


def _grasp_text(line: str, base: str = "synergy_mean") -> str:
    return (
        (EXAMPLES / "precision_sphere.toml")
        .read_text()
        .replace('builtin = "santello"', line)
        .replace('base = "synergy_mean"', f'base = "{base}"')
    )


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_synergy_file_carries_its_mean(tmp_path, suffix):
    syn = santello_synergies()
    q = syn.q_mean + 0.05
    save_synergy_file(tmp_path / f"S{suffix}", syn.S[:, :6], q, SANTELLO_COORDINATES)
    back = load_synergy_file(tmp_path / f"S{suffix}")
    np.testing.assert_array_equal(back.S, syn.S[:, :6])
    np.testing.assert_array_equal(back.q_mean, q)
    (tmp_path / "g.toml").write_text(_grasp_text(f'file = "S{suffix}"'))
    g = load_grasp(tmp_path / "g.toml")
    np.testing.assert_array_equal(g.posture, q)  # base = "synergy_mean": the file's mean
    assert g.S_full.shape == (15, 6)


def test_csv_without_mean_is_refused_with_the_fix(tmp_path):
    S = santello_synergies().S[:, :4]
    np.savetxt(tmp_path / "S.csv", S, delimiter=",")
    (tmp_path / "g.toml").write_text(_grasp_text('csv = "S.csv"'))
    with pytest.raises(GraspFileError) as exc:
        load_grasp(tmp_path / "g.toml")
    assert str(exc.value) == (
        "g.toml: synergies.csv: 'S.csv' has no mean posture; add a row labelled 'mean' (the "
        "posture the synergies are centred on, rad; `synergrasp synergies` writes one) or use "
        "an NPZ file with q_mean, or give the posture explicitly (posture.values, or "
        'posture.base = "zero")'
    )
    assert main(["analyze", str(tmp_path / "g.toml")]) == 2
    # the posture given explicitly: accepted
    (tmp_path / "g.toml").write_text(_grasp_text('csv = "S.csv"', base="zero"))
    assert load_grasp(tmp_path / "g.toml").S_full.shape == (15, 4)


def test_non_orthonormal_columns_warn(tmp_path):
    S = santello_synergies().S[:, :4] * np.array([1.0, 2.0, 1.0, 1.0])
    save_synergy_file(tmp_path / "S.csv", S, santello_synergies().q_mean, SANTELLO_COORDINATES)
    (tmp_path / "g.toml").write_text(_grasp_text('file = "S.csv"'))
    with pytest.warns(SynergyWarning, match=r"not orthonormal \(max \|S\^T S - I\| = 3\)"):
        g = load_grasp(tmp_path / "g.toml")
    # what it changes: the subspaces depend only on the span
    ref = load_grasp(EXAMPLES / "precision_sphere.toml")
    assert g.internal_forces(first=4).ranks() == ref.internal_forces(first=4).ranks()
    save_synergy_file(
        tmp_path / "S.csv",
        S / [1.0, 2.0, 1.0, 1.0],
        santello_synergies().q_mean,
        SANTELLO_COORDINATES,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_grasp(tmp_path / "g.toml")


def test_cli_synergies_writes_npz(tmp_path, capsys):
    rng = np.random.default_rng(1)
    Q, S_true, *_ = _planted(rng, N=300)
    header = ",".join(SANTELLO_COORDINATES)
    np.savetxt(tmp_path / "P.csv", Q, delimiter=",", header=header, comments="")
    assert (
        main(["synergies", str(tmp_path / "P.csv"), "-k", "3", "--out", str(tmp_path / "S.npz")])
        == 0
    )
    out = capsys.readouterr().out
    assert "300 postures of 15 coordinates -> 3 synergies" in out
    f = load_synergy_file(tmp_path / "S.npz")
    ref = synergies_from_postures(Q, 3)
    np.testing.assert_allclose(f.S, ref.S, atol=1e-14)
    np.testing.assert_allclose(f.q_mean, Q.mean(axis=0), atol=1e-14)
    assert f.coordinate_names == SANTELLO_COORDINATES
    assert np.degrees(subspace_angles(f.S, S_true)).max() < 1.0
