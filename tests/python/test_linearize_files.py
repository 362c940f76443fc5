"""`trms linearize` output read by independent readers: the MAT file by
scipy.io.loadmat (what MATLAB users and scipy users load), the JSON by
the standard library; both hold the same model, whose eigenvalues numpy
recomputes, and the linear model's pitch/Um DC gain equals the one of two
trims (a finite difference of steady states, not of rates)."""

import json
import re
import subprocess

import numpy as np
import pytest
import scipy.io


def run(trms_bin, *args):
    return subprocess.run([str(trms_bin), *args], check=True, capture_output=True, text=True)


def test_mat_and_json_agree_and_eigenvalues_recompute(trms_bin, tmp_path):
    j, m = tmp_path / "lin.json", tmp_path / "lin.mat"
    out = run(trms_bin, "linearize", "--um", "1.2", "--json", str(j), "--mat", str(m)).stdout
    assert "pitch pendulum" in out and "controllable" in out
    model = json.loads(j.read_text())
    mat = scipy.io.loadmat(str(m))
    for k in "ABCD":
        assert np.array_equal(mat[k], np.array(model[k])), k
    assert [str(s[0]) for s in mat["state_names"].ravel()] == model["states"]
    eig = np.sort_complex(np.linalg.eigvals(mat["A"]))
    ours = np.sort_complex(mat["eigenvalues"].ravel())
    assert np.allclose(eig, ours, rtol=1e-9)


def test_dc_gain_matches_neighbouring_trims(trms_bin, tmp_path):
    """-C A^-1 B for pitch/Um against (pitch(Um + h) - pitch(Um - h)) / 2h
    of `trms trim` (each a steady state of the nonlinear plant)."""
    j = tmp_path / "lin.json"
    run(trms_bin, "linearize", "--um", "1.2", "--json", str(j), "--mat", str(tmp_path / "x.mat"))
    model = json.loads(j.read_text())
    a, b, c = (np.array(model[k]) for k in "ABC")
    y = model["outputs"].index("pitch")
    dc = -(c[y] @ np.linalg.solve(a, b[:, 0]))

    def pitch(um):
        text = run(trms_bin, "trim", "--um", repr(um)).stdout
        return float(re.search(r"pitch = (\S+)", text).group(1))

    h = 1e-4
    fd = (pitch(1.2 + h) - pitch(1.2 - h)) / (2 * h)
    assert dc == pytest.approx(fd, rel=1e-5)


def test_bad_state_is_a_clear_error(trms_bin, tmp_path):
    r = subprocess.run([str(trms_bin), "linearize", "--state", "0,0,0,0,nan,0,0,0",
                        "--json", str(tmp_path / "a.json"), "--mat", str(tmp_path / "a.mat")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "h_m" in r.stderr, r.stderr
    r = subprocess.run([str(trms_bin), "trim", "--pitch", "-1.5"], capture_output=True, text=True)
    assert r.returncode != 0 and "main motor voltage" in r.stderr, r.stderr
