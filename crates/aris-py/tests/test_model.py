"""The Python package against the command line (the same library, its JSON) and against
independent identities (state space vs direct FRF, a rebuilt file vs a set parameter)."""

import json
import pickle
import re

import numpy as np
import pytest

import aris
from conftest import EXAMPLES, cli_fails, cli_json, close

RIGS = ["braun1980-hydraulic.toml", "braun1980-mechanical.toml", "two-frequency-hydraulic.toml"]
ALL = RIGS + ["five-axis-system.toml", "two-dof-absorber.toml", "matrices-absorber.toml"]


@pytest.mark.parametrize("name", RIGS + ["five-axis-system.toml"])
def test_tune_equals_the_cli_json(name):
    f = EXAMPLES / name
    ref = cli_json("tune", f)
    got = aris.load(f).tune()
    close(got["isolators"], ref["isolators"])


def test_tune_with_a_target_equals_the_cli_json():
    f = EXAMPLES / "braun1980-hydraulic.toml"
    ref = cli_json("tune", f, "--target-hz", "25.5")
    close(aris.load(f).tune(25.5)["isolators"], ref["isolators"])


@pytest.mark.parametrize("name", ALL)
def test_modes_equal_the_cli_json(name):
    f = EXAMPLES / name
    ref = cli_json("modes", f)
    got = aris.load(f).modes()
    for k in ("coordinates", "modes", "rigid_body_modes"):
        close(got[k], ref[k])


@pytest.mark.parametrize("name", ALL)
def test_frf_equals_the_cli_json(name):
    f = EXAMPLES / name
    ref = cli_json("frf", f, "--from", "3", "--to", "60", "--points", "157")
    m = aris.load(f)
    freqs = np.asarray(ref["frequencies_hz"])
    names = [c["name"] for c in ref["channels"]]
    assert names == m.default_channels()
    h = m.frf(freqs)
    assert h.dtype == np.complex128 and h.shape == (len(names), len(freqs))
    for row, c in zip(h, ref["channels"]):
        close(row.real.tolist(), c["re"])
        close(row.imag.tolist(), c["im"])
        assert m.units()[c["name"]] == c["unit"]


def test_frf_of_named_channels_and_input():
    f = EXAMPLES / "braun1980-mechanical.toml"
    ref = cli_json("frf", f, "--from", "1", "--to", "100", "--points", "50", "--log",
                   "--channel", "transmissibility", "--channel", "dz")
    h = aris.load(f).frf(np.asarray(ref["frequencies_hz"]), channels=["transmissibility", "dz"])
    for row, c in zip(h, ref["channels"]):
        close(row.real.tolist(), c["re"])
        close(row.imag.tolist(), c["im"])


@pytest.mark.parametrize("args", [[], ["--from-rest", "--duration", "0.5"], ["--freq", "20"]])
def test_time_equals_the_cli_json(args):
    f = EXAMPLES / "braun1980-hydraulic.toml"
    ref = cli_json("time", f, *args)
    kw = {}
    if "--from-rest" in args:
        kw = {"from_rest": True, "duration": 0.5}
    if "--freq" in args:
        kw = {"freq": 20.0}
    got = aris.load(f).time(**kw)
    for k in ("excitation", "start", "dt_s", "duration_s", "samples", "settling", "channels"):
        close(got[k], ref[k])
    assert got["t"].shape == (ref["samples"],)
    for name, c in ref["channels"].items():
        s = got["series"][name]
        assert s.shape == got["t"].shape
        close(float(np.max(np.abs(s))), c["max_abs_simulated"])


def test_time_at_rotor_harmonics_equals_the_cli_json():
    f = EXAMPLES / "braun1980-hydraulic.toml"
    ref = cli_json("time", f, "--rotor-rpm", "383", "--blades", "4", "--harmonics", "1000,300")
    got = aris.load(f).time(rotor_rpm=383, blades=4, harmonics=[1000, 300])
    close(got["channels"], ref["channels"])


def test_freqs_of_length_0_1_and_a_million():
    m = aris.load(EXAMPLES / "braun1980-hydraulic.toml")
    n = len(m.default_channels())
    assert m.frf([]).shape == (n, 0)
    assert m.frf(np.zeros(0)).shape == (n, 0)
    one = m.frf([27.0])
    assert one.shape == (n, 1)
    big = np.linspace(1.0, 100.0, 1_000_000)
    h = m.frf(big)
    assert h.shape == (n, 1_000_000) and np.all(np.isfinite(h))
    # Reference: the same frequencies a few at a time. The engine may pick another path for
    # a million points; every path agrees with the direct solve to 1e-9 of the channel's size.
    idx = np.array([0, 1, 123_456, 500_000, 999_998, 999_999])
    ref = m.frf(big[idx])
    scale = np.max(np.abs(h), axis=1, keepdims=True)
    assert np.all(np.abs(h[:, idx] - ref) <= 1e-9 * scale)
    close(one[:, 0].real.tolist(), m.frf(np.array([27.0]))[:, 0].real.tolist())


def test_float32_strided_and_list_freqs_equal_the_float64_array():
    m = aris.load(EXAMPLES / "braun1980-mechanical.toml")
    f64 = np.linspace(2.0, 40.0, 101)
    f32 = f64.astype(np.float32)
    assert np.array_equal(m.frf(f32), m.frf(f32.astype(np.float64)))
    strided = np.linspace(2.0, 40.0, 202)[::2]
    assert not strided.flags["C_CONTIGUOUS"]
    assert np.array_equal(m.frf(strided), m.frf(np.ascontiguousarray(strided)))
    assert np.array_equal(m.frf(f64.tolist()), m.frf(f64))
    assert np.array_equal(m.frf(tuple(f64)), m.frf(f64))
    # A reversed (negative-stride) view too.
    assert np.array_equal(m.frf(f64[::-1]), m.frf(f64[::-1].copy()))


@pytest.mark.parametrize(
    "bad, words",
    [
        (np.ones((2, 3)), "1-D"),
        (np.array(5.0), "0-D"),
        ([1.0, float("nan")], "finite"),
        ([1.0, float("inf")], "finite"),
        ([-1.0, 2.0], "at least 0"),
        (["a", "b"], "not an array of numbers"),
    ],
)
def test_bad_freqs_raise_value_error(bad, words):
    m = aris.load(EXAMPLES / "braun1980-hydraulic.toml")
    with pytest.raises(ValueError, match=re.escape(words)):
        m.frf(bad)


def test_unknown_channel_raises_aris_error_naming_the_valid_ones():
    m = aris.load(EXAMPLES / "braun1980-hydraulic.toml")
    with pytest.raises(aris.ArisError, match="transmissibility"):
        m.frf([10.0], channels=["transmisibility"])


def test_a_bad_file_raises_the_cli_message_with_file_line_and_key(tmp_path):
    src = (EXAMPLES / "braun1980-hydraulic.toml").read_text()
    bad = src.replace("m_d = ", "m_dd = ", 1)
    assert bad != src
    p = tmp_path / "bad.toml"
    p.write_text(bad)
    with pytest.raises(aris.ArisError) as e:
        aris.load(p)
    msg = str(e.value)
    code, stderr = cli_fails("tune", p)
    assert code == 2
    first = msg.splitlines()[0]
    line = 1 + bad[: bad.index("m_dd")].count("\n")
    assert first.startswith(f"{p}:{line}:"), first
    assert "m_dd" in first
    # The same rendering as the command line: location, message, source line and caret.
    assert msg in stderr, f"{msg!r} not in {stderr!r}"


def test_bad_toml_text_names_string_line_and_value():
    text = "[rig]\nm_r = 135.0\nm_f = -300.0\n[isolator]\ntype = \"hydraulic\"\nm_d = 1.27\n" \
           "a_p = 7.3e-3\na_s = 1.0e-3\nk_d = 1.0e6\nk_z = 1.3e4\n"
    with pytest.raises(aris.ArisError) as e:
        aris.load(text)
    first = str(e.value).splitlines()[0]
    assert first.startswith("<string>:3:"), first
    assert "m_f" in str(e.value)
    assert isinstance(e.value, ValueError)


def test_a_missing_file_raises_aris_error():
    with pytest.raises(aris.ArisError, match="cannot read the model file"):
        aris.load("no/such/model.toml")


def test_get_and_set_a_parameter_rebuilds_the_model_through_the_files_validation():
    f = EXAMPLES / "braun1980-hydraulic.toml"
    m = aris.load(f)
    paths = [p["path"] for p in m.parameters()]
    assert "isolator.k_d" in paths and "isolator.k_d" in m
    k_d = m["isolator.k_d"]
    before = m.tune()
    h_before = m.frf([10.0, 27.0])
    # Refused values leave the model as it was.
    m_d = m["isolator.m_d"]
    for path, bad in [("isolator.k_d", -1.0), ("isolator.k_d", float("nan")),
                      ("isolator.k_d", float("inf")), ("isolator.m_d", 0.0)]:
        with pytest.raises(aris.ArisError, match=re.escape(path)):
            m[path] = bad
        assert m["isolator.k_d"] == k_d and m["isolator.m_d"] == m_d
        assert m.changes == []
        close(m.tune(), before)
        assert np.array_equal(m.frf([10.0, 27.0]), h_before)
    with pytest.raises(KeyError, match="isolator.k_d"):
        m["isolator.kd"] = 1.0
    with pytest.raises(KeyError):
        m["isolator.kd"]
    # A valid value: the same as loading the hand-edited file.
    m["isolator.k_d"] = 1.6e6
    assert m["isolator.k_d"] == 1.6e6
    src = f.read_text()
    edited = re.sub(r"(?m)^k_d = .*$", "k_d = 1.6e6", src, count=1)
    assert edited != src
    ref = aris.load(edited)
    close(m.tune()["isolators"], ref.tune()["isolators"])
    assert np.array_equal(m.frf([10.0, 27.0]), ref.frf([10.0, 27.0]))


def test_matrices_give_the_same_response_as_the_direct_solve():
    # Independent reference: H(iω) = C (iωI − A)⁻¹ B + D from the exported state space vs
    # the engine's direct frequency response, for every proper output.
    for name in ["braun1980-hydraulic.toml", "two-dof-absorber.toml"]:
        m = aris.load(EXAMPLES / name)
        mx = m.matrices()
        n = len(mx["coordinates"])
        for k in ("M", "C", "K"):
            assert mx[k].shape == (n, n) and np.allclose(mx[k], mx[k].T, rtol=0, atol=0)
        ss = mx["state_space"]
        a, b, c, d = ss["A"], ss["B"], ss["C"], ss["D"]
        assert a.shape[0] == a.shape[1] == b.shape[0] and c.shape[1] == a.shape[0]
        outs = [o for o, p in zip(ss["outputs"], ss["proper"]) if p]
        for f in (3.0, 17.0, 41.0):
            w = 2 * np.pi * f
            hs = c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b) + d
            h = m.frf([f], channels=outs)
            for j, o in enumerate(outs):
                row = ss["outputs"].index(o)
                ref = h[j, 0]
                assert abs(hs[row, 0] - ref) <= 1e-8 * max(abs(ref), 1e-300), (name, o, f)


def test_a_pickled_model_is_the_same_model():
    # A model naming a file (the fuselage modes from UFF): the pickle carries its bytes.
    m = aris.load(EXAMPLES / "five-axis-system-uff.toml")
    p = m.parameters()[0]
    m[p["path"]] = 1.01 * p["value"]
    m2 = pickle.loads(pickle.dumps(m))
    assert m2.changes == m.changes and m2.label == m.label
    f = np.linspace(5, 40, 30)
    assert np.array_equal(m2.frf(f), m.frf(f))


def test_studies_equal_the_cli_study_json(tmp_path):
    f = EXAMPLES / "braun1980-hydraulic.toml"
    m = aris.load(f)
    study = tmp_path / "mc.toml"
    study.write_text(
        'kind = "monte_carlo"\nmetrics = ["antiresonance_hz", "isolation_efficiency.4P"]\n'
        'requirements = ["isolation_efficiency.4P >= 0.99"]\nsamples = 24\nseed = 3\n'
        'sampling = "latin_hypercube"\n[rotor]\nblades = 4\nrpm = 383.0\n'
        '[[parameter]]\npath = "isolator.k_d"\ndistribution = "normal"\ntolerance_rel = 0.02\nk = 3.0\n'
        '[[parameter]]\npath = "isolator.a_s"\ndistribution = "uniform"\nlo = 0.995e-3\nhi = 1.005e-3\n'
    )
    ref = cli_json("study", f, study)
    got = m.monte_carlo(
        {
            "isolator.k_d": {"distribution": "normal", "tolerance_rel": 0.02, "k": 3.0},
            "isolator.a_s": {"distribution": "uniform", "lo": 0.995e-3, "hi": 1.005e-3},
        },
        ["antiresonance_hz", "isolation_efficiency.4P"],
        requirements=["isolation_efficiency.4P >= 0.99"],
        samples=24, seed=3, sampling="latin_hypercube", rotor={"blades": 4, "rpm": 383.0},
    )
    # The same study given as the file's path: the same samples.
    by_path = m.study(str(study))
    for k in got["columns"]:
        assert np.array_equal(got["columns"][k], by_path["columns"][k])
    close(got["yield_fraction"], ref["yield"])
    for mr in ref["metrics"]:
        s = got["summaries"][mr["name"]]
        close([s["mean"], s["std"]], [mr["mean"], mr["std"]])
        close(s["percentiles"], mr["percentiles"])
    assert [x["sample"] for x in got["failures"]] == [x["sample"] for x in ref["failures"]]


def test_sweep_and_sensitivity():
    f = EXAMPLES / "braun1980-hydraulic.toml"
    m = aris.load(f)
    r = m.sweep("isolator.m_d", [1.0, 1.27, 1.5], ["antiresonance_undamped_hz"])
    fa = r["columns"]["antiresonance_undamped_hz"]
    # Reference: tune() of the model with the value set, Eq. (5).
    for v, x in zip([1.0, 1.27, 1.5], fa):
        mm = aris.load(f)
        mm["isolator.m_d"] = v
        close(float(x), mm.tune()["isolators"][0]["antiresonance_hz"]["exact"], rel=1e-9)
    assert r["error"] == [None, None, None]
    s = m.sensitivity(["antiresonance_undamped_hz"], ["isolator.m_d"])
    (only,) = s["metrics"]
    # f_a ∝ M_D^(−1/2) by Eq. (5): S(M_D) = −1/2.
    assert abs(only["ranked"][0][1] + 0.5) < 1e-12
    g = m.sweep("isolator.m_d", {"from": 1.0, "to": 1.5, "points": 3}, ["antiresonance_hz"],
                "isolator.k_d", [0.9e6, 1.0e6])
    assert g["columns"]["isolator.m_d"].tolist() == [1.0, 1.0, 1.25, 1.25, 1.5, 1.5]


def test_study_errors_name_the_key():
    m = aris.load(EXAMPLES / "braun1980-hydraulic.toml")
    with pytest.raises(aris.ArisError, match="metric"):
        m.sweep("isolator.m_d", [1.0], ["no_such_metric"])
    with pytest.raises(aris.ArisError, match="isolator.m_d"):
        m.sweep("isolator.m_d", [-1.0], ["antiresonance_hz"])
    with pytest.raises(aris.ArisError, match="distribution"):
        m.monte_carlo({"isolator.m_d": {"distribution": "cauchy"}}, ["antiresonance_hz"])


def test_frames_when_pandas_is_there():
    pd = pytest.importorskip("pandas")
    m = aris.load(EXAMPLES / "braun1980-hydraulic.toml")
    df = m.sweep("isolator.m_d", [1.0, 1.27], ["antiresonance_hz"], as_frame=True)
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["isolator.m_d", "antiresonance_hz", "error"]
    assert df.attrs["kind"] == "sweep"


def test_generic_model_has_no_tuning_but_has_zeros():
    m = aris.load(EXAMPLES / "two-dof-absorber.toml")
    with pytest.raises(aris.ArisError, match="generic"):
        m.tune()
    z = m.zeros()
    ref = cli_json("zeros", EXAMPLES / "two-dof-absorber.toml")
    first = ref["paths"][0]["antiresonances"][0]["frequency_hz"] if "paths" in ref else None
    if first is not None:
        close(z[0]["frequency_hz"], first)


@pytest.mark.parametrize("name", ["braun1980-hydraulic.toml", "five-axis-system.toml"])
def test_report_writes_the_same_files_as_the_cli(tmp_path, name):
    # The CLI's `aris report FILE --out DIR` is the reference: same file names, the same CSV
    # bytes and the same summary.json (the file name as given aside).
    f = EXAMPLES / name
    cli_dir = tmp_path / "cli"
    cli_json("report", f, "--output", cli_dir)
    m = aris.load(f)
    m.report(tmp_path / "py")
    cli_files = sorted(p.name for p in cli_dir.iterdir())
    py_files = sorted(p.name for p in (tmp_path / "py").iterdir())
    assert py_files == cli_files
    assert "index.html" in py_files
    for n in cli_files:
        if n.endswith(".csv"):
            assert (tmp_path / "py" / n).read_bytes() == (cli_dir / n).read_bytes(), n
    a = json.loads((tmp_path / "py" / "summary.json").read_text())
    b = json.loads((cli_dir / "summary.json").read_text())
    a.pop("file", None)
    b.pop("file", None)
    assert a == b


def test_report_replaces_a_report_and_refuses_other_directories(tmp_path):
    m = aris.load(EXAMPLES / "braun1980-hydraulic.toml")
    d = tmp_path / "r"
    m.report(d)
    (d / "stale.csv").write_text("from an earlier report")
    m.report(d)  # an earlier report (aris's marker there) is replaced whole
    assert not (d / "stale.csv").exists()
    (d / "notes.txt").write_text("not a report file")
    with pytest.raises(OSError, match="which aris did not write"):
        m.report(d)
    assert (d / "notes.txt").exists()
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    with pytest.raises(OSError, match="aris did not write"):
        m.report(other)
    assert (other / "notes.txt").read_text() == "keep me"
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())  # no staging left


def test_an_rpm_study_file_by_path_equals_the_cli_json():
    f = EXAMPLES / "five-axis-system.toml"  # the study names a system's axis
    study = EXAMPLES / "studies" / "rpm-robustness.toml"
    r = aris.load(f).study(str(study))
    ref = cli_json("study", f, study)
    assert r["kind"] == "rpm"
    close(r["rpm"].tolist(), ref["rpm"])
    close([r["nominal_rpm"], r["requirement"]], [ref["nominal_rpm"], ref["requirement"]])
    assert len(r["harmonics"]) == len(ref["harmonics"])
    for h, g in zip(r["harmonics"], ref["harmonics"]):
        assert h["multiple"] == g["multiple"]
        close(h["transmissibility"].tolist(), g["transmissibility"])
        close(h["isolation_efficiency"].tolist(), g["isolation_efficiency"])
        close(list(h["worst"]), [g["worst"]["rpm"], g["worst"]["isolation_efficiency"]])
        if g["bandwidth_rpm"] is None:
            assert h["bandwidth_rpm"] is None
        else:
            close(list(h["bandwidth_rpm"]), [g["bandwidth_rpm"]["from"], g["bandwidth_rpm"]["to"]])
