"""Run-to-failure ensembles (`gearviz features REC … --labels …`): the records of a simulated propagation rank as
the model that made them; labels files, members, refusals; the labels parsing under hypothesis."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gearviz.cli import main
from gearviz.ensemble import MIN_RECORDS, parse_labels, parse_members, read_labels_file
from gearviz.errors import InputError
from gearviz.features import FEATURE_NAMES
from gearviz.measured import read_record
from gearviz.ordertrack import analyse, record_features
from gearviz.pipeline import Pipeline, negligible_features
from gearviz.scenario import Scenario

LEVELS = ("perfect", "slight", "moderate", "severe")
REVS = 2            # short records: the model study below is made with the same n_rev


def _simulate(folder: Path, prefix: str = "", *extra: str) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for lvl in LEVELS:
        out = folder / f"{prefix}{lvl}.npz"
        assert main(["simulate", "--level", lvl, "--revs", str(REVS), "--out", str(out), *extra]) == 0
        paths.append(out)
    return paths


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> list[Path]:
    """`gearviz simulate --level perfect/slight/moderate/severe --revs 2`: one propagation of four records."""
    return _simulate(tmp_path_factory.mktemp("propagation"))


@pytest.fixture(scope="module")
def model():
    """The model study that made them (`gearviz reproduce`'s baseline with the records' length)."""
    return Pipeline().run(Scenario(dynamics={"n_rev": REVS}))


def _labels(values) -> str:
    return ",".join(repr(float(v)) for v in values)


def _read(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _roundoff(values: np.ndarray) -> np.ndarray:
    """Features that hold round-off only in every condition (FSB's odd moments vanish by symmetry, the means of
    the zero-mean signals by construction): below 1e-6 of the largest value of the same indicator on any signal."""
    family = [n.split("-", 1)[1] for n in FEATURE_NAMES]
    big = np.abs(values).max(axis=1)
    scale = np.array([max(big[j] for j, g in enumerate(family) if g == f) for f in family])
    return np.all(np.abs(values) < 1e-6 * scale[:, None], axis=1) | negligible_features(values[None])


# --------------------------------------------------------------------------------------------------
# acceptance: the records of a propagation rank as the model that made them
# --------------------------------------------------------------------------------------------------
def test_records_of_a_propagation_rank_as_the_model(run, model, tmp_path, capsys) -> None:
    out = tmp_path / "out"
    code, stdout, _ = _cli(capsys, "features", *map(str, run), "--labels", _labels(model.labels), "--out", str(out))
    assert code == 0
    assert "4 records, ranked against their labels" in stdout and "top-ranked features of the records" in stdout
    ranking = _read(out / "ranking.csv")
    scored = [r for r in ranking if r["pcc"]]
    model_scored = [s for s in model.ranking if s.pcc is not None]
    assert [r["feature"] for r in scored[:10]] == [s.feature for s in model_scored[:10]]
    noise_free = ~_roundoff(model.mean_features)
    pcc = {r["feature"]: float(r["pcc"]) for r in scored}
    compared = [s for s in model_scored if noise_free[FEATURE_NAMES.index(s.feature)]]
    assert len(compared) >= 100
    worst = max(abs(pcc[s.feature] - s.pcc_mean) for s in compared)
    assert worst < 0.01, worst                                   # measured: 3e-10
    assert {r["feature"] for r in ranking if not r["pcc"]} == {s.feature for s in model.ranking if s.pcc is None}
    # features.csv: the model's values (the starred metrics normalised by the perfect record, as the model's), the
    # trend Eq. 20 of them, units of a record in m
    rows = _read(out / "features.csv")
    assert len(rows) == 4 * len(FEATURE_NAMES)
    got = np.array([[float(r["value"] or "nan") for r in rows if r["file"] == p.name] for p in run]).T
    ok = noise_free & np.all(np.isfinite(model.mean_features), axis=1)
    np.testing.assert_allclose(got[ok], model.mean_features[ok], rtol=1e-6)
    m = model.mean_features[ok]
    trend = np.array([[float(r["trend"] or "nan") for r in rows if r["file"] == p.name] for p in run]).T[ok]
    np.testing.assert_allclose(trend, (m - m[:, :1]) / (m[:, -1:] - m[:, :1]), rtol=1e-5, atol=1e-9)
    unit = {r["feature"]: r["unit"] for r in rows[:len(FEATURE_NAMES)]}
    assert (unit["RAW-F8"], unit["RAW-F7"], unit["DIFF-F29"], unit["RAW-F24"]) == ("m", "m²", "dimensionless", "Hz")
    assert {r["reference"] for r in rows} == {"perfect.npz"}


def test_labels_file_of_a_folder_and_members(run, model, tmp_path, capsys) -> None:
    """`gearviz features DIR` with DIR/labels.csv (file,label,member): two members, the second a propagation at
    another damping; trendability, prognosability and member monotonicity against numpy by hand."""
    folder = tmp_path / "rig"
    other = _simulate(folder, "z10-", "--zeta", "0.1")
    for p in run:
        (folder / p.name).write_bytes(p.read_bytes())
    lab = [float(v) for v in model.labels]
    rows = ["label,file,member"] + [f"{v!r},{p.name},run-a" for v, p in zip(lab, run, strict=True)] \
        + [f"{v!r},{p.name},run-b" for v, p in zip(lab, other, strict=True)]
    (folder / "labels.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "out"
    code, stdout, _ = _cli(capsys, "features", str(folder), "--out", str(out))
    assert code == 0, stdout
    assert "2 members (run-a, run-b)" in stdout
    feats = _read(out / "features.csv")
    names = [p.name for p in run] + [p.name for p in other]
    v = np.array([[float(r["value"] or "nan") for r in feats if r["file"] == n] for n in names]).T   # (114, 8)
    assert {r["reference"] for r in feats if r["member"] == "run-b"} == {"z10-perfect.npz"}
    a, b = v[:, :4], v[:, 4:]
    ranking = {r["feature"]: r for r in _read(out / "ranking.csv")}
    for f in ("RAW-F10", "FSB-F11", "DIFF-F29", "RES-F21"):
        j = FEATURE_NAMES.index(f)
        r = ranking[f]
        assert float(r["trendability"]) == pytest.approx(abs(np.corrcoef(a[j], b[j])[0, 1]), rel=1e-9)
        ends = np.array([a[j, -1], b[j, -1]])
        travel = np.mean([abs(a[j, -1] - a[j, 0]), abs(b[j, -1] - b[j, 0])])
        assert float(r["prognosability"]) == pytest.approx(np.exp(-np.std(ends, ddof=1) / travel), rel=1e-9)
        mono = [abs(np.sum(np.diff(x[j]) > 0) - np.sum(np.diff(x[j]) < 0)) / 3 for x in (a, b)]
        assert float(r["member_monotonicity"]) == pytest.approx(np.mean(mono))
        from scipy.stats import pearsonr
        assert float(r["pcc"]) == pytest.approx(pearsonr(v[j], lab + lab).statistic, rel=1e-9)
    assert ranking["RAW-F3"]["reason"] and not ranking["RAW-F3"]["trendability"]   # unscored: no metric either
    # the same files and labels given on the command line: the same ranking
    code2, csv_out, _ = _cli(capsys, "features", *(str(folder / n) for n in names), "--labels", _labels(lab + lab),
                             "--members", ",".join(["run-a"] * 4 + ["run-b"] * 4))
    assert code2 == 0
    assert list(csv.DictReader(io.StringIO(csv_out))) == _read(out / "ranking.csv")
    # the folder with --labels: its records in name order (moderate, perfect, severe, slight, then z10-…), its
    # labels.csv not among them
    by_name = sorted(names)
    code3, csv_folder, _ = _cli(capsys, "features", str(folder), "--labels",
                                _labels([lab[names.index(n) % 4] for n in by_name]),
                                "--members", ",".join("run-b" if n.startswith("z10-") else "run-a" for n in by_name))
    assert code3 == 0
    got = list(csv.DictReader(io.StringIO(csv_folder)))
    assert [r["feature"] for r in got] == [r["feature"] for r in _read(out / "ranking.csv")]


def test_lifetime_order_is_the_labels_and_the_reference_option(run, model, tmp_path, capsys) -> None:
    """Files given in any order rank alike (each member runs in label order); --members a,a,b,b normalise b's starred
    metrics by its lowest label, --reference FILE every record's by that file."""
    lab = [float(v) for v in model.labels]
    order = [2, 0, 3, 1]
    outs = {}
    for key, files, labels, extra in [("given", run, lab, []), ("shuffled", [run[i] for i in order], [lab[i] for i in order], []),
                                      ("members", run, lab, ["--members", "a,a,b,b"]),
                                      ("reference", run, lab, ["--members", "a,a,b,b", "--reference", str(run[0])])]:
        outs[key] = tmp_path / key
        assert main(["features", *map(str, files), "--labels", _labels(labels), "--out", str(outs[key]), *extra]) == 0
    capsys.readouterr()
    a, b = _read(outs["given"] / "ranking.csv"), _read(outs["shuffled"] / "ranking.csv")
    assert [r["feature"] for r in a] == [r["feature"] for r in b]
    np.testing.assert_allclose([float(r["pcc"] or "nan") for r in a], [float(r["pcc"] or "nan") for r in b], rtol=1e-12)
    key = lambda r: (r["file"], r["feature"])   # noqa: E731
    assert sorted(_read(outs["given"] / "features.csv"), key=key) == sorted(_read(outs["shuffled"] / "features.csv"), key=key)
    refs = {r["file"]: r["reference"] for r in _read(outs["members"] / "features.csv")}
    assert refs == {"perfect.npz": "perfect.npz", "slight.npz": "perfect.npz", "moderate.npz": "moderate.npz",
                    "severe.npz": "moderate.npz"}
    rows = _read(outs["reference"] / "features.csv")
    assert {r["reference"] for r in rows} == {"perfect.npz"}
    # with the perfect record as every reference the values are the one-member run's again; the trend is per member
    given = {key(r): r for r in _read(outs["given"] / "features.csv")}
    assert all(r["value"] == given[key(r)]["value"] for r in rows)
    severe = {r["feature"]: r["trend"] for r in rows if r["file"] == "severe.npz"}
    moderate = {r["feature"]: r["trend"] for r in rows if r["file"] == "moderate.npz"}
    assert severe["RAW-F10"] == "1.0" and moderate["RAW-F10"] in ("0.0", "-0.0")


def test_mixed_sampling_rates_are_allowed(run, tmp_path, capsys) -> None:
    fast = tmp_path / "moderate-150k.npz"
    assert main(["simulate", "--level", "moderate", "--revs", str(REVS), "--fs", "150e3", "--out", str(fast)]) == 0
    capsys.readouterr()
    files = [run[0], fast, run[3]]
    code, out, err = _cli(capsys, "features", *map(str, files), "--labels", "0,1,2")
    assert code == 0, err
    assert "sampling rates or record lengths differ: allowed" in err
    rows = list(csv.DictReader(io.StringIO(out)))
    assert len(rows) == len(FEATURE_NAMES)
    # per record: the features of the single record's analysis, normalised by the perfect one
    ref = analyse(read_record(run[0]), "y1", angle="angle")
    mid = analyse(read_record(fast), "y1", angle="angle")
    assert mid.record.fs > 1.4 * ref.record.fs
    want = record_features(mid.signals, ref.signals)
    out_dir = tmp_path / "o"
    assert main(["features", *map(str, files), "--labels", "0,1,2", "--out", str(out_dir)]) == 0
    got = {r["feature"]: r["value"] for r in _read(out_dir / "features.csv") if r["file"] == fast.name}
    for j, f in enumerate(FEATURE_NAMES):
        assert (got[f] == "" and not np.isfinite(want[j])) or float(got[f]) == want[j], f


# --------------------------------------------------------------------------------------------------
# refusals: one line, exit 2, naming the flag, the file or the column
# --------------------------------------------------------------------------------------------------
def _csv(path: Path, samples: int) -> Path:
    t = np.arange(samples) / 10e3
    np.savetxt(path, np.column_stack([t, np.sin(2 * np.pi * 440 * t)]), delimiter=",", header="t,acc", comments="")
    return path


@pytest.mark.parametrize("extra, words", [
    (["--labels", "0,1,2"], ["--labels", "3 labels for 4 records"]),
    (["--labels", "0,1,x,3"], ["--labels", "label 3", "'x' is not a number"]),
    (["--labels", "0,1,nan,3"], ["--labels", "label 3", "not a finite number"]),
    (["--labels", "1,1,1,1"], ["--labels", "all labels are equal"]),
    (["--labels", "0,1,2,3", "--members", "a,a,b"], ["--members", "3 member names for 4 records"]),
    (["--labels", "0,1,2,3", "--members", "a,a,a,b"], ["--members", "member 'b' has 1 record"]),
    (["--labels", "0,1,2,3", "--labels-file", "x.csv"], ["--labels", "give the labels once"]),
    (["--labels", "0,1,2,3", "--out", "ranking.csv"], ["--out", "is a folder"]),
    ([], ["--labels", "give one damage label per record"]),
])
def test_refusals_name_the_flag(run, extra, words, capsys) -> None:
    code, _, err = _cli(capsys, "features", *map(str, run), *extra)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err


def test_refusals_of_records_and_labels_files(run, tmp_path, capsys) -> None:
    code, _, err = _cli(capsys, "features", str(run[0]), str(run[1]), "--labels", "0,1")
    assert code == 2 and "--labels" in err and f"at least {MIN_RECORDS} records" in err
    # a record that fails its analysis is named: too short for two revolutions at 30 Hz
    good = [_csv(tmp_path / f"good{i}.csv", 4000) for i in range(2)]
    short = _csv(tmp_path / "short.csv", 400)
    code, _, err = _cli(capsys, "features", *map(str, good), str(short), "--labels", "0,1,2", "--shaft-hz", "30")
    assert code == 2 and "short.csv" in err and "revolutions" in err, err
    code, _, err = _cli(capsys, "features", str(run[0]), str(run[1]), str(tmp_path / "gone.npz"), "--labels", "0,1,2")
    assert code == 2 and "gone.npz" in err and "no such file" in err, err
    # a folder without labels.csv; a labels file without a row for a record; a bad label on its line
    folder = tmp_path / "empty"
    folder.mkdir()
    code, _, err = _cli(capsys, "features", str(folder))
    assert code == 2 and "--labels-file" in err and "labels.csv" in err
    lf = tmp_path / "lab.csv"
    lf.write_text("file,label\nperfect.npz,0\nslight.npz,1\nother.npz,2\n")
    code, _, err = _cli(capsys, "features", *map(str, run[:3]), "--labels-file", str(lf))
    assert code == 2 and "lab.csv" in err and "moderate.npz" in err and "column 'file'" in err, err
    lf.write_text("file,label\nperfect.npz,0\nslight.npz,zero\nmoderate.npz,2\n")
    code, _, err = _cli(capsys, "features", *map(str, run[:3]), "--labels-file", str(lf))
    assert code == 2 and "lab.csv, column 'label'" in err and "line 3" in err, err


def test_labels_file_reader(tmp_path) -> None:
    f = tmp_path / "labels.csv"
    f.write_text("Member,FILE,Label\r\nx, r1.csv ,0.5\r\n\r\nx,r2.csv,1e-1\ny,r3.wav,2\n")
    rows = read_labels_file(f)
    assert [(r.file, r.label, r.member) for r in rows] == [("r1.csv", 0.5, "x"), ("r2.csv", 0.1, "x"), ("r3.wav", 2.0, "y")]
    for text, words in [("file,label\n", "at least 3 records"), ("name,label\na,1\n", "header file,label[,member]"),
                        ("file,label\na,1\nb\n", "line 3 has 1 fields"), ("file,label\na,1\na,2\nc,3\n", "listed twice"),
                        ("", "empty"), ("file,label,member\na,1,\nb,2,x\nc,3,x\n", "line 2: a member name")]:
        f.write_text(text)
        with pytest.raises(InputError) as e:
            read_labels_file(f)
        assert words in str(e.value) and "labels.csv" in e.value.field
    with pytest.raises(InputError, match="no such labels file"):
        read_labels_file(tmp_path / "none.csv")


# --------------------------------------------------------------------------------------------------
# the labels parsing under hypothesis
# --------------------------------------------------------------------------------------------------
finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=MIN_RECORDS, max_size=40).filter(lambda v: len(set(v)) > 1),
       st.sampled_from([",", ", ", " ,", " , "]))
def test_labels_round_trip(values, sep) -> None:
    got = parse_labels(sep.join(repr(v) for v in values), len(values))
    assert got.tolist() == [float(v) for v in values]


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=80), st.integers(0, 12))
def test_any_labels_text_is_parsed_or_refused_naming_the_flag(text, n) -> None:
    try:
        got = parse_labels(text, n)
    except InputError as e:
        assert e.field == "--labels"
        return
    assert got.shape == (n,) and np.all(np.isfinite(got)) and n >= MIN_RECORDS and np.ptp(got) > 0


_WORD = st.text(alphabet="abcXYZ019_-. ", min_size=1, max_size=12).filter(lambda w: w.strip())


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(_WORD, finite, _WORD), min_size=3, max_size=12).filter(lambda rows: len({r[1] for r in rows}) > 1))
def test_labels_file_round_trip(tmp_path_factory, rows) -> None:
    f = tmp_path_factory.mktemp("lab") / "labels.csv"
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["file", "label", "member"])
    w.writerows([f"{i}-{name}", repr(v), m] for i, (name, v, m) in enumerate(rows))
    f.write_text(buf.getvalue())
    got = read_labels_file(f)
    assert [(r.file, r.label, r.member) for r in got] == [(f"{i}-{n}".strip(), float(v), m.strip())
                                                          for i, (n, v, m) in enumerate(rows)]


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=60), st.integers(1, 10))
def test_any_members_text_is_parsed_or_refused_naming_the_flag(text, n) -> None:
    try:
        got = parse_members(text, n)
    except InputError as e:
        assert e.field == "--members"
        return
    assert len(got) == n and all(m and m == m.strip() for m in got)
