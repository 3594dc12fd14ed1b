"""`gearviz reproduce` and `gearviz simulate`: files, formats, and agreement with direct computations."""

import csv
import json

import numpy as np
import pytest
from scipy import stats

from gearviz.cli import main
from gearviz.reproduce import reproduce


@pytest.fixture(scope="session")
def outdir(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    reproduce(out, seeds=2, quiet=True)
    return out


def test_reproduce_writes_every_file(outdir):
    for name in ("table2.json", "features.csv", "ranking.json", "damping.json", "noise.json", "stable.json",
                 "recommended.json", "report.html"):
        assert (outdir / name).stat().st_size > 0, name
    assert json.loads((outdir / "table2.json").read_text()).keys() == {"slight", "moderate", "severe"}
    assert list(json.loads((outdir / "damping.json").read_text())) == ["0.0", "0.05", "0.1", "0.15"]
    noise = json.loads((outdir / "noise.json").read_text())
    assert list(noise) == ["none", "10", "0", "-10"]
    assert {"feature", "pcc", "spearman", "monotonicity", "pcc_mean", "pcc_std"} <= set(noise["0"][0])


def test_ranking_equals_pearsonr_over_features_csv(outdir):
    with open(outdir / "features.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["feature", "perfect", "slight", "moderate", "severe"]
    assert len(rows) == 115
    values = {r[0]: np.array([float(v) for v in r[1:]]) for r in rows[1:]}
    labels = [0.0, 3 * np.pi / 194 * 3, 18 * np.pi / 194, 36 * np.pi / 194]
    ranking = json.loads((outdir / "ranking.json").read_text())
    assert len(ranking) == 114
    scored = [r for r in ranking if r["pcc"] is not None]
    for r in scored:
        assert r["pcc"] == pytest.approx(stats.pearsonr(values[r["feature"]], labels).statistic, abs=1e-9)
    assert [abs(r["pcc"]) for r in scored] == sorted((abs(r["pcc"]) for r in scored), reverse=True)
    for r in ranking:
        if r["pcc"] is None:
            assert r["reason"]


def test_stable_and_recommended_are_consistent(outdir):
    stable = json.loads((outdir / "stable.json").read_text())
    rec = json.loads((outdir / "recommended.json").read_text())
    assert len(stable) == 10
    assert [s["feature"] for s in stable] == rec["stable"]
    assert set(rec["recommended"]) <= set(rec["stable"]) & set(rec["damping_insensitive"])
    worst = [s["worst_abs_pcc"] for s in stable]
    assert worst == sorted(worst, reverse=True)


def test_cli_simulate_writes_npz(tmp_path):
    out = tmp_path / "severe.npz"
    assert main(["simulate", "--level", "severe", "--zeta", "0.1", "--snr", "10", "--seed", "3", "--out", str(out)]) == 0
    d = np.load(out)
    assert set(d.files) == {"t", "angle", "y1", "raw", "res", "diff", "fsb", "params"}
    p = json.loads(str(d["params"]))
    assert p["dynamics"]["zeta"] == 0.1 and p["snr_db"] == 10 and p["layout"]["name"] == "severe"
    assert d["t"].shape == d["raw"].shape == d["fsb"].shape
    np.testing.assert_allclose(d["raw"], d["res"] + (d["raw"] - d["res"]))
    np.testing.assert_allclose(d["res"], d["diff"] + d["fsb"], atol=1e-12 * np.abs(d["res"]).max())


@pytest.mark.parametrize("argv, field", [
    (["simulate", "--zeta", "-0.5"], "zeta"),
    (["simulate", "--revs", "0"], "n_rev"),
    (["simulate", "--fs", "2000"], "fs"),
    (["simulate", "--set", "m1=1e9"], "--set m1: 1e+09 kg is outside the allowed range [0.001, 1000] kg"),
    (["simulate", "--set", "Z1=19.5"], "--set Z1: must be a whole number in [8, 200]"),
    (["simulate", "--set", "k1=stiff"], "--set k1: 'stiff' is not a number"),
    (["simulate", "--set", "mass=1"], "--set: give FIELD=VALUE with FIELD one of Z1, Z2,"),
    (["simulate", "--set", "solver=Euler"], "--set solver: must be one of 'BDF', 'Radau'"),
])
def test_cli_simulate_errors_name_the_field(argv, field, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path / "x.npz")]) == 2
    assert field in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()


def test_cli_simulate_set_takes_any_schema_field(tmp_path):
    """``--set`` reaches the gear pair and the dynamic model: the record written is the API's for those fields."""
    from gearviz.api import simulate
    from gearviz.geometry import GearPair

    out = tmp_path / "z25.npz"
    assert main(["simulate", "--set", "Z1=25", "--set", "m1=0.8", "--set", "I1=none", "--out", str(out)]) == 0
    d = np.load(out)
    p = json.loads(str(d["params"]))
    assert p["dynamics"]["Z1"] == 25 and p["dynamics"]["m1"] == 0.8
    ref = simulate(pair=GearPair(Z1=25), dynamics={"m1": 0.8, "n_rev": 4, "fs": 100e3})
    np.testing.assert_array_equal(d["raw"], ref.raw)


def test_cli_rejects_non_numeric_snr(tmp_path):
    with pytest.raises(SystemExit):
        main(["simulate", "--snr", "loud", "--out", str(tmp_path / "x.npz")])


def test_cli_simulate_arrays_give_the_pipelines_features(tmp_path, outdir):
    """One chain: the arrays `gearviz simulate --out` writes for the four presets give
    exactly the features of the same scenario through the pipeline (what `reproduce` writes to features.csv)."""
    from gearviz.features import feature_matrix
    from gearviz.pipeline import Pipeline
    from gearviz.scenario import Scenario

    sets, fs = [], []
    for lvl in ("perfect", "slight", "moderate", "severe"):
        out = tmp_path / f"{lvl}.npz"
        assert main(["simulate", "--level", lvl, "--out", str(out)]) == 0
        d = np.load(out)
        sets.append({k: d[k] for k in ("raw", "res", "diff", "fsb")})
        fs.append(json.loads(str(d["params"]))["record"]["fs_order_hz"])
        assert d["t"].shape == d["angle"].shape == d["y1"].shape == d["raw"].shape
    assert fs[0] == fs[-1]
    expected = Pipeline().run(Scenario()).mean_features
    got = feature_matrix(sets, fs[0], healthy_index=0)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(expected))
    ok = np.isfinite(expected)
    np.testing.assert_allclose(got[ok], expected[ok], rtol=1e-12, atol=0)
    with open(outdir / "features.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["feature", "perfect", "slight", "moderate", "severe"]
    csv_values = np.array([[float(v) for v in r[1:]] for r in rows[1:]])
    np.testing.assert_allclose(got[ok], csv_values[ok], rtol=1e-12, atol=0)
