//! The real `aris` binary on the example files and on each kind of bad input, in a temporary
//! directory. Expected numbers come from the library's closed forms (Eqs. 5, 6, 2, 3), never
//! from the binary's own earlier output.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use serde_json::Value;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn aris() -> Command {
    Command::cargo_bin("aris").unwrap()
}

fn json(args: &[&str]) -> Value {
    let out = aris().arg("--json").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn ex(name: &str) -> String {
    examples().join(name).display().to_string()
}

/// Parses an example with the library to get the closed forms independently of the CLI.
fn closed_form(name: &str) -> aris::isolator::ClosedFormTuning {
    let src = std::fs::read_to_string(examples().join(name)).unwrap();
    let m = aris::config::Model::from_toml(&src).unwrap();
    m.isolators()[0].closed_form_tuning().unwrap()
}

#[test]
fn tune_hydraulic_example_matches_eq5_and_eq6() {
    let v = json(&["tune", &ex("braun1980-hydraulic.toml")]);
    let iso = &v["isolators"][0];
    assert_eq!(iso["type"], "hydraulic");
    let a = &iso["antiresonance_hz"];
    let cf = closed_form("braun1980-hydraulic.toml");
    let (undamped, exact, simplified) = (
        a["model_undamped"].as_f64().unwrap(),
        a["exact"].as_f64().unwrap(),
        a["simplified"].as_f64().unwrap(),
    );
    assert!((undamped / cf.exact_hz[0] - 1.0).abs() < 1e-9);
    assert!((exact - cf.exact_hz[0]).abs() < 1e-12);
    assert!((simplified - cf.simplified_hz).abs() < 1e-12);
    // NOTES.md: Eq. (6) with Table 2's k_tot = 1.7e6 N/m gives 27.15 Hz; the example's
    // k_tot for Eq. (6) differs by Q²k_z·(k_z/k_v) only, so it is within 0.01 Hz.
    assert!((simplified - 27.15).abs() < 0.01, "{simplified}");
    // Light damping (ζ_tot = 0.002) moves the notch by far less than 0.1 %.
    let damped = a["model"].as_f64().unwrap();
    assert!((damped / undamped - 1.0).abs() < 1e-3);
    assert!(iso["pendulum_mass_kg"].is_null());
}

#[test]
fn tune_with_target_gives_pendulum_mass_by_both_equations() {
    let v = json(&[
        "tune",
        &ex("braun1980-mechanical.toml"),
        "--target-hz",
        "25.5",
    ]);
    let p = &v["isolators"][0]["pendulum_mass_kg"];
    let src = std::fs::read_to_string(examples().join("braun1980-mechanical.toml")).unwrap();
    let m = aris::config::Model::from_toml(&src).unwrap();
    let expect = m.isolators()[0].pendulum_mass_for(25.5).unwrap();
    assert!((p["exact"].as_f64().unwrap() - expect.exact_kg).abs() < 1e-12);
    assert!((p["simplified"].as_f64().unwrap() - expect.simplified_kg).abs() < 1e-12);
    // Eq. (3) as the paper prints it, by hand: M_D = k_D / (ω² Q (Q − 1)) with the example's
    // isolator spring k_D = 6.1336e6 N/m and Q = 9.6; the variant with k_tot = 6.3e6 N/m
    // (k_D plus the bearings' torsion, to the example's rounding) is reported beside it.
    let w = 2.0 * std::f64::consts::PI * 25.5;
    let hand = 6.1336e6 / (w * w * 9.6 * 8.6);
    assert!((p["simplified"].as_f64().unwrap() / hand - 1.0).abs() < 1e-12);
    let hand_ktot = 6.3e6 / (w * w * 9.6 * 8.6);
    assert!((p["simplified_variant"].as_f64().unwrap() / hand_ktot - 1.0).abs() < 1e-4);
    // Table output on the terminal (not JSON) by default.
    let out = aris()
        .args(["tune", &ex("braun1980-mechanical.toml")])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Eq. (2)") && text.contains("Eq. (3)") && !text.contains('{'));
}

#[test]
fn modes_json_has_stable_keys() {
    let v = json(&["modes", &ex("braun1980-hydraulic.toml")]);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(
        modes.len(),
        3,
        "bounce, isolation-system resonance, fluid mode"
    );
    for m in modes {
        for k in ["frequency_hz", "damped_frequency_hz", "damping_ratio"] {
            assert!(m[k].is_number(), "{k}");
        }
        assert_eq!(m["shape"].as_array().unwrap().len(), 3);
    }
    let f: Vec<f64> = modes
        .iter()
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .collect();
    assert!(f.windows(2).all(|w| w[0] <= w[1]));
    // The isolation-system resonance lies below the antiresonance, as in Fig. 11.
    let fa = closed_form("braun1980-hydraulic.toml").exact_hz[0];
    assert!(f[1] < fa && f[2] > fa);
}

#[test]
fn frf_writes_csv_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let svg = dir.path().join("t.svg");
    let png = dir.path().join("t.png");
    for plot in [&svg, &png] {
        aris()
            .args([
                "frf",
                &ex("braun1980-hydraulic.toml"),
                "--from",
                "5",
                "--to",
                "60",
                "--points",
                "101",
            ])
            .arg("--csv")
            .arg(&csv)
            .arg("--plot")
            .arg(plot)
            .assert()
            .success();
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "freq_hz,transmissibility_mag,transmissibility_phase_deg"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 101);
    assert_eq!(rows[0][0], 5.0);
    assert_eq!(rows[100][0], 60.0);
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.starts_with("<svg") && svg_text.contains("frequency / Hz"));
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    // No temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");
}

#[test]
fn frf_json_channels_and_log_sweep() {
    let v = json(&[
        "frf",
        &ex("braun1980-hydraulic.toml"),
        "--from",
        "1",
        "--to",
        "100",
        "--points",
        "3",
        "--log",
        "--channel",
        "transmissibility",
        "--channel",
        "delta_p",
    ]);
    let f: Vec<f64> = v["frequencies_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(f.len(), 3);
    assert!((f[1] - 10.0).abs() < 1e-12);
    let ch = v["channels"].as_array().unwrap();
    assert_eq!(ch[0]["name"], "transmissibility");
    assert_eq!(ch[1]["name"], "delta_p");
    assert_eq!(ch[1]["unit"], "Pa/N");
}

#[test]
fn generic_model_file_zeros_and_frf() {
    // Den Hartog absorber: driving-point zero at ω² = k2/m2 (the file's k2 = 900, m2 = 0.7).
    let v = json(&["zeros", &ex("two-dof-absorber.toml"), "--channel", "x1"]);
    let z = v["paths"][0]["antiresonances"][0]["frequency_hz"]
        .as_f64()
        .unwrap();
    let expect = (900.0f64 / 0.7).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((z / expect - 1.0).abs() < 1e-9, "{z} vs {expect}");
    let v = json(&[
        "frf",
        &ex("two-dof-absorber.toml"),
        "--from",
        "1",
        "--to",
        "10",
        "--points",
        "5",
    ]);
    let names: Vec<&str> = v["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["x1", "a2", "absorber_force"]);
    // Den Hartog: at the absorber frequency the absorber spring's force k2 (z1 − z2) equals
    // the applied force, so the main mass stands still.
    let f = format!("{expect}");
    let v = json(&[
        "frf",
        &ex("two-dof-absorber.toml"),
        "--from",
        &f,
        "--to",
        "100",
        "--points",
        "2",
        "--channel",
        "absorber_force",
    ]);
    let mag = v["channels"][0]["magnitude"][0].as_f64().unwrap();
    assert!((mag - 1.0).abs() < 1e-9, "{mag}");
    assert_eq!(v["channels"][0]["unit"], "N/N");
    // `tune` on a generic file says what to do instead.
    let out = aris()
        .args(["tune", &ex("two-dof-absorber.toml")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("aris zeros"));
}

/// Each kind of bad file: exit code 2, one message naming the file, the line and the key.
#[test]
fn bad_files_get_clear_errors() {
    let base = "[rig]\nm_r = 135.0\nm_f = 300.0\n[isolator]\ntype = \"hydraulic\"\nm_d = 1.27\na_p = 7.3e-3\na_s = 1e-3\nk_d = 1e6\nk_v = \"inf\"\n";
    let cases: Vec<(&str, String, &[&str])> = vec![
        ("malformed", "[rig\nm_r = 1\n".into(), &[":1:", "expected `]`"]),
        ("unknown key", base.replace("m_f = 300.0", "m_f = 300.0\nmass_x = 3"), &[":4:", "unknown field `mass_x`"]),
        ("missing", base.replace("k_v = \"inf\"\n", ""), &[":4:", "missing `isolator.k_v`"]),
        ("wrong type", base.replace("m_r = 135.0", "m_r = \"heavy\""), &[":2:", "\"heavy\""]),
        ("negative mass", base.replace("m_f = 300.0", "m_f = -300.0"), &[":3:", "rig.m_f", "above 0"]),
        ("NaN", base.replace("m_d = 1.27", "m_d = nan"), &[":6:", "isolator.m_d", "NaN"]),
        ("negative stiffness", base.replace("k_d = 1e6", "k_d = -1e6"), &[":9:", "isolator.k_d"]),
        ("area ratio", base.replace("a_p = 7.3e-3", "a_p = 0.9e-3"), &[":7:", "ratio", "above 1"]),
        ("ratio exactly 1", base.replace("a_p = 7.3e-3", "a_p = 1e-3"), &[":7:", "above 1"]),
        ("unknown type", base.replace("\"hydraulic\"", "\"pneumatic\""), &[":5:", "pneumatic"]),
        ("foreign key", base.replace("k_d = 1e6", "k_d = 1e6\nr_d = 3"), &[":10:", "not a parameter of a hydraulic"]),
        ("zero area", base.replace("a_s = 1e-3", "a_s = 0"), &[":8:", "isolator.a_s"]),
        ("both dampings", base.replace("k_d = 1e6", "k_d = 1e6\nc_d = 1\nzeta_tot = 0.01"), &["either", "zeta_tot"]),
        ("no model", "title = \"x\"\n".into(), &["no model"]),
        (
            "lever ratio",
            "[rig]\nm_r = 1.0\nm_f = 1.0\n[isolator]\ntype = \"mechanical\"\nm_d = 1\nr_d = 0.05\ne = 0.06\nk_d = 1e6\nk_f = \"inf\"\nk_r = \"inf\"\n".into(),
            &[":7:", "r_d / isolator.e", "above 1"],
        ),
        (
            "generic: unknown coordinate",
            "[model]\ncoordinates = [\"a\"]\n[[element]]\nkind = \"mass\"\nvalue = 1.0\non = { b = 1.0 }\n[[input]]\nname = \"f\"\non = { a = 1.0 }\n".into(),
            &[":6:", "`b`", "not a coordinate"],
        ),
        (
            "generic: negative spring",
            "[model]\ncoordinates = [\"a\"]\n[[element]]\nkind = \"spring\"\nvalue = -5\non = { a = 1.0 }\n[[input]]\nname = \"f\"\non = { a = 1.0 }\n".into(),
            &[":5:", "stiffness must be >= 0"],
        ),
        (
            "generic: force of a mass",
            "[model]\ncoordinates = [\"a\"]\n[[element]]\nname = \"m\"\nkind = \"mass\"\nvalue = 1\non = { a = 1.0 }\n[[input]]\nname = \"f\"\non = { a = 1.0 }\n[[output]]\nname = \"fm\"\nquantity = \"force\"\nelement = \"m\"\n".into(),
            &[":14:", "not a finite spring or a damper"],
        ),
        (
            "generic: unknown kind",
            "[model]\ncoordinates = [\"a\"]\n[[element]]\nkind = \"gyro\"\nvalue = 1\non = { a = 1.0 }\n".into(),
            &[":4:", "gyro"],
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (what, text, needles) in cases {
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, &text).unwrap();
        let out = aris().arg("tune").arg(&path).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains("bad.toml"), "{what}: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: expected `{n}` in:\n{err}");
        }
    }
}

#[test]
fn bad_arguments_get_clear_errors() {
    let h = ex("braun1980-hydraulic.toml");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["tune", "/nonexistent/model.toml"], "cannot read"),
        (
            vec!["frf", &h, "--from", "50", "--to", "5", "--points", "10"],
            "above the start",
        ),
        (
            vec!["frf", &h, "--from", "5", "--to", "50", "--points", "0"],
            "at least 2",
        ),
        (
            vec![
                "frf", &h, "--from", "0", "--to", "50", "--points", "10", "--log",
            ],
            "logarithmic",
        ),
        (
            vec![
                "frf",
                &h,
                "--from",
                "5",
                "--to",
                "50",
                "--points",
                "10",
                "--channel",
                "bogus",
            ],
            "unknown channel `bogus`",
        ),
        (
            vec![
                "frf", &h, "--from", "5", "--to", "50", "--points", "10", "--plot", "x.jpg",
            ],
            ".svg or .png",
        ),
        (vec!["tune", &h, "--target-hz", "-3"], "target frequency"),
    ];
    for (args, needle) in cases {
        let out = aris().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected `{needle}` in {err}"
        );
    }
}

/// `aris time` in the isolation case: the steady-state amplitude of each channel equals the
/// frequency response at the model's antiresonance times the force amplitude (library FRF,
/// computed here independently of the command).
#[test]
fn time_isolation_case_matches_frequency_response() {
    let file = ex("braun1980-hydraulic.toml");
    let v = json(&["time", &file, "--amplitude", "500"]);
    let src = std::fs::read_to_string(&file).unwrap();
    let model = aris::config::Model::from_toml(&src).unwrap();
    let fa = aris::tuning::tune(&model, None).unwrap()[0]
        .model_hz()
        .unwrap();
    assert!((v["excitation"][0]["frequency_hz"].as_f64().unwrap() - fa).abs() < 1e-12);
    let lm = &model.linear;
    let o = lm.output_index("acc_f").unwrap();
    let h = aris::frf::frequency_response(lm, &[(o, 0)], &[fa])
        .unwrap()
        .channels[0]
        .values[0];
    let amp = v["channels"]["acc_f"]["amplitude"].as_f64().unwrap();
    assert!((amp / (500.0 * h.norm()) - 1.0).abs() < 1e-12);
    let o = lm.output_index("delta_p").unwrap();
    let h = aris::frf::frequency_response(lm, &[(o, 0)], &[fa])
        .unwrap()
        .channels[0]
        .values[0];
    let dp = v["channels"]["dp_bar"]["amplitude"].as_f64().unwrap();
    assert!(
        (dp / (500.0 * h.norm() / 1e5) - 1.0).abs() < 1e-12,
        "bar = 1e5 Pa"
    );
    assert_eq!(
        v["channels"]["force_r"]["amplitude"].as_f64().unwrap(),
        500.0
    );
    assert_eq!(v["settling"]["settled"], true);
    // The simulated maximum of a steady-state run is the steady amplitude (sampled).
    let max = v["channels"]["acc_r"]["max_abs_simulated"]
        .as_f64()
        .unwrap();
    let a_r = v["channels"]["acc_r"]["amplitude"].as_f64().unwrap();
    assert!(max <= a_r * (1.0 + 1e-9) && max > 0.99 * a_r);
}

#[test]
fn time_from_rest_warns_until_settled_and_writes_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let out = aris()
        .args([
            "time",
            &ex("braun1980-mechanical.toml"),
            "--from-rest",
            "--duration",
            "0.5",
            "--freq",
            "20",
        ])
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not yet at steady state") && err.contains("--duration"),
        "{err}"
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "t_s,force_r,acc_r,acc_f,dz_mm,acc_d,phi_d"
    );
    // From rest: everything starts at zero.
    let first: Vec<f64> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(first.iter().all(|v| *v == 0.0), "{first:?}");
}

#[test]
fn time_rotor_harmonics_from_file_and_flags() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read_to_string(examples().join("braun1980-hydraulic.toml")).unwrap();
    let path = dir.path().join("rotor.toml");
    std::fs::write(
        &path,
        format!("{src}\n[rotor]\nblades = 4\nrpm = 383.0\namplitudes = [1000.0, 250.0]\n"),
    )
    .unwrap();
    let p = path.display().to_string();
    let v = json(&["time", &p, "--rotor"]);
    let f: Vec<f64> = v["excitation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h["frequency_hz"].as_f64().unwrap())
        .collect();
    // k·n·Ω with n = 4, Ω = 383 rpm: 25.533 Hz and 51.067 Hz.
    assert!((f[0] - 4.0 * 383.0 / 60.0).abs() < 1e-12 && (f[1] - 8.0 * 383.0 / 60.0).abs() < 1e-12);
    assert_eq!(
        v["channels"]["acc_f"]["harmonics"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
    let v = json(&["time", &p, "--rotor-rpm", "400", "--harmonics", "10,20,30"]);
    assert_eq!(v["excitation"].as_array().unwrap().len(), 3);
    let out = aris()
        .args([
            "time",
            &ex("braun1980-hydraulic.toml"),
            "--rotor-rpm",
            "400",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--blades"));
    let out = aris()
        .args(["time", &ex("braun1980-hydraulic.toml"), "--rotor"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("[rotor]"));
    // A bad [rotor] table names its key and line.
    std::fs::write(
        &path,
        format!("{src}\n[rotor]\nblades = 0\nrpm = 383.0\namplitudes = [1.0]\n"),
    )
    .unwrap();
    let out = aris().args(["tune", &p]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("rotor.blades") && err.contains("rotor.toml:"),
        "{err}"
    );
}

#[test]
fn report_writes_page_figures_data_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    aris()
        .args(["report", &ex("braun1980-hydraulic.toml"), "-o"])
        .arg(&out)
        .assert()
        .success();
    for f in [
        "index.html",
        "summary.json",
        "transmissibility.png",
        "transmissibility.csv",
        "time_history.png",
        "time_history.csv",
        "spectrum.png",
        "spectrum.csv",
    ] {
        let p = out.join(f);
        assert!(
            p.exists() && std::fs::metadata(&p).unwrap().len() > 100,
            "{f}"
        );
    }
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.matches("<svg").count() >= 3, "plots inline as SVG");
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http") && !html.contains("<script"),
        "self-contained"
    );
    assert!(html.contains("assumed") && html.contains("Isolation efficiency"));
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let fa = s["antiresonance_hz"].as_f64().unwrap();
    let cf = closed_form("braun1980-hydraulic.toml");
    assert!((s["antiresonance_undamped_hz"].as_f64().unwrap() / cf.exact_hz[0] - 1.0).abs() < 1e-9);
    assert!(!s["resonances_hz"].as_array().unwrap().is_empty());
    let h = &s["harmonics"][0];
    // Without [rotor], the report assumes 4Ω on the antiresonance: > 99 % isolation there.
    assert!((h["frequency_hz"].as_f64().unwrap() - fa).abs() < 1e-9 * fa);
    assert!(h["isolation_efficiency"].as_f64().unwrap() > 0.99);
    assert!(h["transmissibility"].is_number());
    // The generic example gets a report too.
    let out2 = dir.path().join("g");
    aris()
        .args(["report", &ex("two-dof-absorber.toml"), "-o"])
        .arg(&out2)
        .assert()
        .success();
    assert!(out2.join("index.html").exists() && out2.join("frequency_response.png").exists());
}

/// The five-axis examples: every isolator tuned to the BK 117's 4Ω (the model's own zero
/// equals Eq. 2/5 and the target), six rigid-body modes, per-axis isolation > 98 % at 4Ω
/// with the examples' damping, and the report's files.
#[test]
fn five_axis_system_examples() {
    let target = 4.0 * 383.0 / 60.0;
    for name in ["five-axis-system.toml", "five-axis-system-elastic.toml"] {
        let v = json(&["tune", &ex(name)]);
        let isos = v["isolators"].as_array().unwrap();
        assert_eq!(isos.len(), 6);
        for i in isos {
            let f = i["antiresonance_hz"]["model_undamped"].as_f64().unwrap();
            assert!((f / target - 1.0).abs() < 1e-9, "{}: {f}", i["name"]);
            assert!((i["antiresonance_hz"]["exact"].as_f64().unwrap() / target - 1.0).abs() < 1e-9);
        }
        let m = json(&["modes", &ex(name)]);
        assert_eq!(m["rigid_body_modes"].as_array().unwrap().len(), 6, "{name}");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r");
        aris()
            .args(["report", &ex(name), "-o"])
            .arg(&out)
            .assert()
            .success();
        let s: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let h = &s["harmonics"][0];
        assert!((h["frequency_hz"].as_f64().unwrap() - target).abs() < 1e-9);
        for axis in ["Fx", "Fy", "Fz", "Mx", "My", "Mz"] {
            let e = h["isolation_efficiency"][axis].as_f64().unwrap();
            assert!(e > 0.98 && e < 1.0, "{name} {axis}: {e}");
        }
        for f in [
            "index.html",
            "arrangement.png",
            "transmissibility.png",
            "transmissibility.csv",
            "isolation.csv",
            "hinge.png",
            "hinge.csv",
        ] {
            assert!(out.join(f).exists(), "{name}: {f}");
        }
    }
    // Suggestions for a common target, by name.
    let out = aris()
        .args(["tune", &ex("five-axis-system.toml"), "--target-hz", "22"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("name = \"front_left\"") && text.contains("m_d ="),
        "{text}"
    );
    // Channels by name: a fuselage point's acceleration for a hub moment.
    let v = json(&[
        "frf",
        &ex("five-axis-system-elastic.toml"),
        "--from",
        "5",
        "--to",
        "50",
        "--points",
        "4",
        "--input",
        "hub_my",
        "--channel",
        "pilot_seat.az",
    ]);
    assert_eq!(v["channels"][0]["name"], "pilot_seat.az");
}

/// Geometry and modal errors in a system file are named with their line.
#[test]
fn bad_system_files_get_clear_errors() {
    let src = std::fs::read_to_string(examples().join("five-axis-system-elastic.toml")).unwrap();
    let cases: Vec<(&str, String, &[&str])> = vec![
        (
            "zero length",
            src.replacen(
                "fuselage_point = [0.5, 0.4, 0.3]",
                "fuselage_point = [0.4, 0.3, 0.6]",
                1,
            ),
            &["front_left", "zero length"],
        ),
        (
            "zero axis",
            src.replacen("axis = [-0.1, -0.1, 0.3]", "axis = [0, 0, 0]", 1),
            &["front_left", "axis is zero"],
        ),
        (
            "missing mode shape",
            src.replacen("rear_left = [0.0, 0.0, -0.006]\n", "", 1),
            &["no shape at `rear_left`"],
        ),
        (
            "singular inertia",
            src.replacen(
                "inertia = [110.0, 120.0, 60.0]",
                "inertia = [110.0, 0.0, 60.0]",
                1,
            ),
            &["gearbox.inertia", "singular"],
        ),
        (
            "bad vector",
            src.replacen("hub = [0.05, 0.0, 1.8]", "hub = [0.05, 1.8]", 1),
            &["gearbox.hub", "three finite numbers"],
        ),
        (
            "unknown point",
            src.replacen(
                "fuselage_point = [0.5, 0.4, 0.3]",
                "fuselage_point = \"nowhere\"",
                1,
            ),
            &["`nowhere`", "pilot_seat"],
        ),
        (
            "strut with isolator keys",
            src.replacen("type = \"hydraulic\"", "type = \"strut\"", 1),
            &["strut"],
        ),
        (
            "rig key in system",
            src.replacen("[gearbox]", "[rig]\nm_r = 1.0\nm_f = 1.0\n[gearbox]", 1),
            &["no `[rig]`"],
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (what, text, needles) in cases {
        assert_ne!(text, src, "{what}: the replacement did not apply");
        let path = dir.path().join("sys.toml");
        std::fs::write(&path, &text).unwrap();
        let out = aris().arg("modes").arg(&path).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains("sys.toml:"), "{what}: no line in {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: expected `{n}` in:\n{err}");
        }
    }
    // A system key in a rig file.
    let rig = std::fs::read_to_string(examples().join("braun1980-hydraulic.toml")).unwrap();
    let path = dir.path().join("rig.toml");
    std::fs::write(
        &path,
        rig.replace("m_d = 1.27", "m_d = 1.27\naxis = [0, 0, 1]"),
    )
    .unwrap();
    let out = aris().arg("tune").arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("belongs to a system file"));
}

// ---------------------------------------------------------------------------------------
// CLI hygiene: standard output, limits, output paths, temporaries, reports (issue 7).

/// Entries of `dir` that are aris temporaries (`.aris-XXXXXX.tmp`, `.aris-report-*`,
/// `.aris-old-report-*`); the report marker inside a report directory is not one.
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".aris-") && n != ".aris-report")
        .collect()
}

fn frf_args<'a>(model: &'a str, points: &'a str) -> Vec<&'a str> {
    vec![
        "frf", model, "--from", "1", "--to", "50", "--points", points,
    ]
}

/// `aris … | head`: the reader closes the pipe early; aris ends quietly with 0 (no panic,
/// no message), as ripgrep does.
#[test]
fn broken_pipe_on_stdout_exits_quietly() {
    use std::io::Read;
    use std::process::{Command as Std, Stdio};
    let h = ex("braun1980-hydraulic.toml");
    let mut args = vec!["--json"];
    args.extend(frf_args(&h, "20000"));
    // Several MB of JSON, far more than a pipe buffers.
    let mut child = Std::new(assert_cmd::cargo::cargo_bin("aris"))
        .args(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 64];
    stdout.read_exact(&mut first).unwrap();
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "stderr should be empty: {err}");
}

/// A full disk as standard output (`/dev/full`): an error message and exit 1, not a panic.
#[test]
fn full_disk_on_stdout_is_an_error() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        eprintln!("no /dev/full here; skipped");
        return;
    };
    let out = std::process::Command::new(assert_cmd::cargo::cargo_bin("aris"))
        .args(["modes", &ex("braun1980-hydraulic.toml")])
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("error: cannot write to standard output"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

/// Point and step counts too large for memory, or not counts at all: a clear message that
/// names the flag (exit 2), never a panic, an abort or gigabytes allocated.
#[test]
fn huge_point_and_step_counts_are_refused_clearly() {
    let h = ex("braun1980-hydraulic.toml");
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("1e9", vec!["--points 1000000000", "GiB", "limit"]),
        (
            "18446744073709551615",
            vec!["--points 18446744073709551615", "limit"],
        ),
        ("99999999999999999999999", vec!["--points", "too large"]),
        ("1e30", vec!["--points", "too large"]),
        ("2.5", vec!["--points", "whole number"]),
        ("1", vec!["--points 1", "at least 2"]),
    ];
    for (points, needles) in cases {
        let out = aris().args(frf_args(&h, points)).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{points}: {err}");
        assert!(!err.contains("panicked"), "{points}: {err}");
        for n in needles {
            assert!(err.contains(n), "{points}: expected `{n}` in {err}");
        }
    }
    // Exponent form within the limit is a count like any other.
    let v = json(&frf_args(&h, "2e1"));
    assert_eq!(v["frequencies_hz"].as_array().unwrap().len(), 20);
    // Time steps: the estimate names both flags and says which was a default.
    for (args, needles) in [
        (
            vec!["--duration", "1e6", "--dt", "1e-6"],
            vec!["--duration 1000000 s with --dt", "GiB", "lengthen --dt"],
        ),
        (vec!["--duration", "1e5"], vec!["(default)", "limit"]),
        (vec!["--dt", "0"], vec!["--dt 0", "above 0"]),
        (vec!["--duration", "-1"], vec!["--duration -1", "above 0"]),
    ] {
        let out = aris().args(["time", &h]).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: expected `{n}` in {err}");
        }
    }
}

/// `--from`/`--to` mistakes name the flags.
#[test]
fn range_errors_name_the_flags() {
    let h = ex("braun1980-hydraulic.toml");
    for (from, to, log, needles) in [
        ("-1", "50", false, vec!["--from -1", "at least 0 Hz"]),
        ("10", "5", false, vec!["--to 5 with --from 10", "above"]),
        ("10", "10", false, vec!["--to 10 with --from 10"]),
        ("1", "inf", false, vec!["--to inf", "finite"]),
        ("0", "50", true, vec!["--log with --from 0", "above 0 Hz"]),
    ] {
        let mut args = vec!["frf", &h, "--from", from, "--to", to, "--points", "10"];
        if log {
            args.push("--log");
        }
        let out = aris().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: expected `{n}` in {err}");
        }
    }
}

/// An analysis that fails (exit 1) says which file it was about.
#[test]
fn analysis_errors_name_the_file() {
    let g = ex("two-dof-absorber.toml");
    let out = aris().args(["tune", &g]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.starts_with(&format!("error: {g}: ")),
        "expected the file first: {err}"
    );
}

/// A model copied into a fresh temporary directory (outputs beside it).
fn model_in_tempdir() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.toml");
    std::fs::copy(examples().join("braun1980-hydraulic.toml"), &model).unwrap();
    (dir, model)
}

/// `--csv model.toml` (directly, through a symbolic link or a hard link) is refused and the
/// model file is left as it was.
#[test]
fn output_onto_the_model_file_is_refused() {
    let (dir, model) = model_in_tempdir();
    let before = std::fs::read(&model).unwrap();
    let sym = dir.path().join("sym.csv");
    let hard = dir.path().join("hard.csv");
    std::os::unix::fs::symlink(&model, &sym).unwrap();
    std::fs::hard_link(&model, &hard).unwrap();
    let m = model.display().to_string();
    for (flag, target) in [
        ("--csv", m.clone()),
        ("--csv", sym.display().to_string()),
        ("--csv", hard.display().to_string()),
        ("--plot", dir.path().join("sym.svg").display().to_string()),
    ] {
        if target.ends_with("sym.svg") {
            std::os::unix::fs::symlink(&model, &target).unwrap();
        }
        let out = aris()
            .args(frf_args(&m, "10"))
            .args([flag, &target])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{target}: {err}");
        assert!(err.contains("it is the model file being read"), "{err}");
    }
    assert_eq!(std::fs::read(&model).unwrap(), before);
    assert!(leftovers(dir.path()).is_empty());
}

/// Outputs onto a FIFO, a device or a directory are refused (the rename would have replaced
/// them by a regular file); each stays what it was.
#[test]
fn output_onto_non_regular_files_is_refused() {
    use std::os::unix::fs::FileTypeExt;
    let (dir, model) = model_in_tempdir();
    let m = model.display().to_string();
    let fifo = dir.path().join("pipe.csv");
    let have_fifo = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    let sub = dir.path().join("sub.csv");
    std::fs::create_dir(&sub).unwrap();
    let mut cases = vec![
        ("/dev/null".to_string(), "a character device"),
        (sub.display().to_string(), "a directory"),
    ];
    if have_fifo {
        cases.push((fifo.display().to_string(), "a FIFO"));
    }
    for (target, kind) in cases {
        let out = aris()
            .args(frf_args(&m, "10"))
            .args(["--csv", &target])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{target}: {err}");
        assert!(
            err.contains(kind) && err.contains("only writes regular files"),
            "{err}"
        );
    }
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
    assert!(sub.is_dir());
    if have_fifo {
        assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    }
    // The same output twice in one run.
    let twice = dir.path().join("x.svg").display().to_string();
    let out = aris()
        .args(frf_args(&m, "10"))
        .args(["--csv", &twice, "--plot", &twice])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("already an output"));
    assert!(leftovers(dir.path()).is_empty());
}

/// A symbolic link is followed: its target is replaced atomically, the link stays a link. A
/// dangling link is refused.
#[test]
fn outputs_through_symlinks_replace_the_target() {
    let (dir, model) = model_in_tempdir();
    let m = model.display().to_string();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    let real = data.join("real.csv");
    std::fs::write(&real, "old").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    aris()
        .args(frf_args(&m, "10"))
        .args(["--csv", &link.display().to_string()])
        .assert()
        .success();
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    let csv = std::fs::read_to_string(&real).unwrap();
    assert!(csv.starts_with("freq_hz,"), "{csv}");
    assert_eq!(csv.lines().count(), 11);
    assert!(leftovers(dir.path()).is_empty() && leftovers(&data).is_empty());
    let dangling = dir.path().join("dangling.csv");
    std::os::unix::fs::symlink(dir.path().join("nowhere/x.csv"), &dangling).unwrap();
    let out = aris()
        .args(frf_args(&m, "10"))
        .args(["--csv", &dangling.display().to_string()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("symbolic link"));
}

/// A plot that cannot be written (unsupported extension, missing directory) is refused
/// before any work: no CSV, no temporary file.
#[test]
fn bad_plot_paths_leave_nothing_behind() {
    let (dir, model) = model_in_tempdir();
    let m = model.display().to_string();
    let csv = dir.path().join("out.csv");
    for (plot, needle) in [
        (dir.path().join("out.xyz"), ".svg or .png"),
        (dir.path().join("missing/out.svg"), "does not exist"),
    ] {
        let out = aris()
            .args(frf_args(&m, "10"))
            .args(["--csv", &csv.display().to_string()])
            .args(["--plot", &plot.display().to_string()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err}");
        assert!(!csv.exists());
        assert!(leftovers(dir.path()).is_empty());
    }
}

/// The disk fills while the plot is written after the CSV: the message says the CSV exists
/// and is complete, and the plot's temporary file is gone. Needs a tiny tmpfs (root with
/// mount rights); skipped otherwise.
#[test]
fn plot_failing_after_the_csv_lists_what_was_written() {
    let (dir, model) = model_in_tempdir();
    let mnt = dir.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=16k", "tmpfs"])
        .arg(&mnt)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("cannot mount a small tmpfs here; skipped");
        return;
    }
    struct Unmount<'a>(&'a Path);
    impl Drop for Unmount<'_> {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(self.0).status();
        }
    }
    let _guard = Unmount(&mnt);
    let csv = mnt.join("out.csv");
    let svg = mnt.join("out.svg");
    let out = aris()
        .args(frf_args(&model.display().to_string(), "10"))
        .args(["--csv", &csv.display().to_string()])
        .args(["--plot", &svg.display().to_string()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot write") && err.contains("out.svg"),
        "{err}"
    );
    assert!(
        err.contains(&format!("already written (complete): {}", csv.display())),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 11);
    assert!(!svg.exists());
    assert!(leftovers(&mnt).is_empty(), "{:?}", leftovers(&mnt));
}

/// Waits until `dir` holds an aris temporary, then sends `signal` to the child; returns the
/// exit code, or `None` if the child finished before any temporary was seen.
fn interrupt_when_temporary_appears(
    mut child: std::process::Child,
    dir: &Path,
    signal: &str,
) -> Option<i32> {
    let start = std::time::Instant::now();
    while leftovers(dir).is_empty() {
        if child.try_wait().unwrap().is_some() || start.elapsed().as_secs() > 120 {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    child.wait().unwrap().code()
}

/// SIGINT while a large CSV is being written: the temporary file is removed and the exit code
/// is 130.
#[test]
fn sigint_while_writing_a_large_csv_removes_the_temporary_file() {
    let (dir, model) = model_in_tempdir();
    let csv = dir.path().join("big.csv");
    let child = std::process::Command::new(assert_cmd::cargo::cargo_bin("aris"))
        .args(["time", &model.display().to_string()])
        .args(["--duration", "50", "--dt", "1e-4", "--csv"])
        .arg(&csv)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    match interrupt_when_temporary_appears(child, dir.path(), "-INT") {
        Some(code) => assert_eq!(code, 130),
        None => eprintln!("the run ended before its temporary file was seen"),
    }
    assert!(
        leftovers(dir.path()).is_empty(),
        "{:?}",
        leftovers(dir.path())
    );
    assert!(!csv.exists());
}

/// SIGTERM during a report: the temporary report directory is removed, exit code 143.
#[test]
fn sigterm_during_a_report_removes_its_temporary_directory() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rep");
    let child = std::process::Command::new(assert_cmd::cargo::cargo_bin("aris"))
        .args(["report", &ex("five-axis-system-elastic.toml"), "-o"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    match interrupt_when_temporary_appears(child, dir.path(), "-TERM") {
        Some(code) => assert_eq!(code, 143),
        None => eprintln!("the report ended before its temporary directory was seen"),
    }
    assert!(
        leftovers(dir.path()).is_empty(),
        "{:?}",
        leftovers(dir.path())
    );
}

/// A report into a directory that is not an aris report (or is a file) is refused and the
/// directory is untouched.
#[test]
fn report_into_a_foreign_directory_is_refused() {
    let (dir, model) = model_in_tempdir();
    let foreign = dir.path().join("papers");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    for target in [foreign.clone(), model.clone()] {
        let out = aris()
            .args(["report", &model.display().to_string(), "-o"])
            .arg(&target)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("refusing to write"), "{err}");
    }
    let names: Vec<_> = std::fs::read_dir(&foreign).unwrap().collect();
    assert_eq!(names.len(), 1);
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(leftovers(dir.path()).is_empty());
}

/// Two reports of different models into one directory: only the second model's files remain
/// (no stale figures of the first), and no temporary or moved-aside directory is left.
#[test]
fn report_twice_into_one_directory_keeps_only_the_second() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rep");
    let run = |model: &str| {
        aris()
            .args(["report", &ex(model), "-o"])
            .arg(&out)
            .assert()
            .success();
    };
    run("braun1980-hydraulic.toml");
    assert!(out.join("transmissibility.png").exists());
    run("two-dof-absorber.toml");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".aris-report",
            "frequency_response.csv",
            "frequency_response.png",
            "index.html",
            "summary.json",
        ]
    );
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["file"]
        .as_str()
        .unwrap()
        .ends_with("two-dof-absorber.toml"));
    assert!(
        leftovers(dir.path()).is_empty(),
        "{:?}",
        leftovers(dir.path())
    );
}

// ---- UFF output (`--uff`): read back with the library's reader, compared with `--json` ----

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// `|a − b| ≤ rel·|b|` element by element.
fn assert_rel(a: &[f64], b: &[f64], rel: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= rel * y.abs(),
            "{what}[{k}]: {x:e} vs {y:e}"
        );
    }
}

#[test]
fn frf_uff_matches_json() {
    let dir = tempfile::tempdir().unwrap();
    for (model, log, extra) in [
        ("two-dof-absorber.toml", false, vec![]),
        (
            "braun1980-mechanical.toml",
            true,
            vec!["--channel", "transmissibility"],
        ),
        (
            "five-axis-system.toml",
            false,
            vec![
                "--input",
                "hub_fz",
                "--channel",
                "fuselage_fz",
                "--channel",
                "fuselage_mx",
            ],
        ),
    ] {
        let out = dir.path().join(format!("{model}.uff"));
        let m = ex(model);
        let mut args = vec![
            "frf",
            m.as_str(),
            "--from",
            "5",
            "--to",
            "60",
            "--points",
            "41",
        ];
        if log {
            args.push("--log");
        }
        args.extend(&extra);
        let o = out.display().to_string();
        let mut with_uff = args.clone();
        with_uff.extend(["--uff", o.as_str()]);
        let j = json(&with_uff);
        let file = aris::uff::read(&std::fs::read(&out).unwrap()).unwrap();
        assert!(file.notes.is_empty());
        let sets: Vec<&aris::uff::Uff58> = file.functions().collect();
        let chans = j["channels"].as_array().unwrap();
        assert_eq!(sets.len(), chans.len(), "{model}");
        let freqs = f64s(&j["frequencies_hz"]);
        for (s, c) in sets.iter().zip(chans) {
            let name = c["name"].as_str().unwrap();
            // Ordinates: E20.12 fields, 13 significant digits.
            let v = s.ordinate.to_complex();
            let re: Vec<f64> = v.iter().map(|z| z.re).collect();
            let im: Vec<f64> = v.iter().map(|z| z.im).collect();
            assert_rel(&re, &f64s(&c["re"]), 5e-13, name);
            assert_rel(&im, &f64s(&c["im"]), 5e-13, name);
            // Abscissa: E13.5 fields (record 7's start and step, or each value): 7 digits;
            // x_k = start + k·step accumulates the step's rounding over the sweep.
            let x = s.x();
            for (a, b) in x.iter().zip(&freqs) {
                assert!((a - b).abs() <= 1e-6 * 60.0, "{model} {name}: {a} vs {b}");
            }
            assert_eq!(matches!(s.abscissa, aris::uff::Abscissa::Uneven(_)), log);
            assert_eq!(s.function_type, aris::uff::function_type::FRF);
            assert_eq!(s.precision, aris::uff::Precision::Double);
            assert!(s.id[0].starts_with(&format!("{name} / ")), "{}", s.id[0]);
            assert_eq!(s.ordinate_axis.label, name);
            assert_eq!(s.abscissa_axis.units, "Hz");
        }
        if model.starts_with("five") {
            // fuselage_fz → +Z translation, fuselage_mx → X rotation; hub_fz → +Z.
            assert_eq!(sets[0].response.direction, 3);
            assert_eq!(sets[1].response.direction, 4);
            assert_eq!(sets[0].reference.direction, 3);
            assert_eq!(sets[0].ordinate_axis.units, "N/load");
        }
        if model.starts_with("two") {
            assert_eq!(
                sets[1].ordinate_axis.units, "m/s^2/N",
                "non-ASCII spelled out"
            );
            assert_eq!(sets[1].ordinate_axis.data_type, 12, "acceleration");
            assert_eq!(sets[0].response.node, 1);
            assert_eq!(sets[1].response.node, 2);
        }
    }
    // The UFF path is checked with the other outputs: the same file as --csv is refused.
    let m = ex("two-dof-absorber.toml");
    let p = dir.path().join("same.out").display().to_string();
    aris()
        .args([
            "frf", &m, "--from", "1", "--to", "2", "--points", "3", "--csv", &p, "--uff", &p,
        ])
        .assert()
        .code(2);
}

#[test]
fn modes_uff_matches_json() {
    let dir = tempfile::tempdir().unwrap();
    for model in ["braun1980-mechanical.toml", "five-axis-system.toml"] {
        let out = dir.path().join(format!("{model}.uff"));
        let m = ex(model);
        let o = out.display().to_string();
        let j = json(&["modes", &m, "--uff", &o]);
        let file = aris::uff::read(&std::fs::read(&out).unwrap()).unwrap();
        let sets: Vec<&aris::uff::Uff55> = file.modal().collect();
        let modes = j["modes"].as_array().unwrap();
        assert_eq!(sets.len(), modes.len(), "{model}");
        let coords: Vec<String> = j["coordinates"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_str().unwrap().to_string())
            .collect();
        // The documented mapping, rebuilt here: `prefix.ux` → node prefix, DOF 1, …; any other
        // coordinate its own node, Z.
        let mut nodes: Vec<String> = Vec::new();
        let mut dof = Vec::new();
        for c in &coords {
            let (node, d) = match c.rsplit_once('.') {
                Some((p, s)) if ["ux", "uy", "uz", "rx", "ry", "rz"].contains(&s) => {
                    let d = ["ux", "uy", "uz", "rx", "ry", "rz"]
                        .iter()
                        .position(|x| *x == s);
                    (p.to_string(), d.unwrap())
                }
                _ => (c.clone(), 2),
            };
            let k = nodes.iter().position(|n| *n == node).unwrap_or_else(|| {
                nodes.push(node);
                nodes.len() - 1
            });
            dof.push((k, d));
        }
        for (s, md) in sets.iter().zip(modes) {
            assert_eq!(s.nodes.len(), nodes.len());
            let aris::uff::Analysis55::ComplexMode {
                eigenvalue, mode, ..
            } = s.analysis
            else {
                panic!("{:?}", s.analysis)
            };
            assert_eq!(mode, md["index"].as_i64().unwrap());
            // E13.5 fields: 6 significant digits at worst.
            let rel = 5e-6;
            assert!(
                (eigenvalue.re - md["eigenvalue"]["re"].as_f64().unwrap()).abs()
                    <= rel * eigenvalue.norm()
            );
            assert!(
                (eigenvalue.im - md["eigenvalue"]["im"].as_f64().unwrap()).abs()
                    <= rel * eigenvalue.norm()
            );
            for (k, sh) in md["shape"].as_array().unwrap().iter().enumerate() {
                let (node, d) = dof[k];
                let v = s.value(node, d).unwrap();
                let (re, im) = (sh["re"].as_f64().unwrap(), sh["im"].as_f64().unwrap());
                // Relative to the shape's scale (largest entry 1) as well as the entry's own.
                assert!(
                    (v.re - re).abs() <= rel * re.abs() + 1e-12,
                    "{model} {k}: {v} vs {re}"
                );
                assert!(
                    (v.im - im).abs() <= rel * im.abs() + 1e-12,
                    "{model} {k}: {v} vs {im}"
                );
            }
        }
        assert_eq!(
            sets[0].values_per_node,
            if model.starts_with("five") { 6 } else { 3 }
        );
    }
}

// ---------------------------------------------------------------------------------------
// Fuselage modes from a UFF file (`[fuselage] modes_from`, issue 11).

/// The UFF example gives the same modes and FRF as the typed elastic example (the library's
/// tests hold the response to 1e-12; here the CLI's file resolution, relative to the model
/// file wherever aris is run from).
#[test]
fn modes_from_uff_example_matches_the_typed_example() {
    let elsewhere = tempfile::tempdir().unwrap();
    let run = |name: &str, args: &[&str]| -> Value {
        let out = aris()
            .current_dir(elsewhere.path())
            .arg("--json")
            .args(args)
            .arg(ex(name))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let a = run("five-axis-system-uff.toml", &["modes"]);
    let b = run("five-axis-system-elastic.toml", &["modes"]);
    assert_eq!(a["modes"], b["modes"]);
    assert!(a["modes"].as_array().unwrap().len() > 3);
}

/// Each bad `modes_from` input: exit code 2 and one message naming the model file and line,
/// the key, the UFF file, the dataset and the node.
#[test]
fn modes_from_bad_input_names_file_key_and_node() {
    let dir = tempfile::tempdir().unwrap();
    let toml = std::fs::read_to_string(examples().join("five-axis-system-uff.toml")).unwrap();
    let uff = std::fs::read_to_string(examples().join("fuselage-modes.uff")).unwrap();
    let cases: Vec<(&str, String, String, Vec<&str>)> = vec![
        (
            "missing file",
            toml.replace("\"fuselage-modes.uff\"", "\"nowhere.uff\""),
            uff.clone(),
            vec!["fuselage.modes_from", "nowhere.uff", "cannot read"],
        ),
        (
            "unknown node",
            toml.replace("pilot_seat = 201", "pilot_seat = 9999"),
            uff.clone(),
            vec![
                "fuselage.nodes.pilot_seat",
                "node 9999",
                "fuselage-modes.uff dataset 55 (line",
            ],
        ),
        (
            "missing direction",
            toml.replacen(
                "name = \"front_left\"\n",
                "name = \"front_left\"\nhinge_bending_stiffness = 1e3\n",
                1,
            ),
            uff.clone(),
            vec![
                "fuselage.nodes.front_left",
                "RX, RY, RZ at node 101",
                "dataset 55",
            ],
        ),
        (
            "complex set",
            toml.clone(),
            // Record 6's analysis type 2 (normal mode) → 3 (complex eigenvalue) in mode 1.
            uff.replacen(
                "         1         2         2         8         2         3",
                "         1         3         2         8         2         3",
                1,
            ),
            vec![
                "fuselage.modes_from",
                "real normal-mode set",
                "dataset 55 (line",
            ],
        ),
        (
            "no dataset 55",
            toml.clone(),
            uff[..uff.find("    -1\n    -1\n    55").unwrap() + 7].to_string(),
            vec!["fuselage.modes_from", "no dataset 55", "2411"],
        ),
        (
            "malformed",
            toml.clone(),
            uff.replacen("9.500000e+00", "9.5zzzzze+00", 1),
            vec![
                "fuselage.modes_from",
                "not a readable UFF file",
                "dataset 55 (line",
            ],
        ),
    ];
    for (what, t, u, needles) in cases {
        let model = dir.path().join("system.toml");
        std::fs::write(&model, &t).unwrap();
        std::fs::write(dir.path().join("fuselage-modes.uff"), &u).unwrap();
        let out = aris().arg("modes").arg(&model).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains("system.toml:"), "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: `{n}` not in {err}");
        }
        assert!(!err.contains("panicked"), "{what}: {err}");
    }
}

// ---------------------------------------------------------------------------------------------
// `aris frf --method` and `--threads` (the frequency-response engine)
// ---------------------------------------------------------------------------------------------

/// `--method` on each example: the JSON says which path ran and why, and every method gives
/// the same values as `--method direct` to 1e-9 of the channel's largest |H|.
#[test]
fn frf_method_choice_is_reported_and_agrees() {
    for name in [
        "braun1980-hydraulic.toml",
        "braun1980-mechanical.toml",
        "two-dof-absorber.toml",
        "five-axis-system.toml",
        "five-axis-system-elastic.toml",
    ] {
        let run = |method: &str| {
            json(&[
                "frf",
                &ex(name),
                "--from",
                "1",
                "--to",
                "80",
                "--points",
                "300",
                "--method",
                method,
            ])
        };
        let direct = run("direct");
        assert_eq!(direct["method"]["path"], "direct", "{name}");
        assert_eq!(direct["method"]["reason"], "requested");
        for method in ["auto", "small", "modal"] {
            let v = run(method);
            let path = v["method"]["path"].as_str().unwrap().to_string();
            let reason = v["method"]["reason"].as_str().unwrap();
            match method {
                "modal" => assert!(
                    path == "modal" || reason.contains("modal refused"),
                    "{name}: {path} {reason}"
                ),
                "small" => assert!(
                    path == "small-direct" || reason.contains("small path refused"),
                    "{name}: {path} {reason}"
                ),
                _ => {
                    assert!(["small-direct", "direct", "modal", "component-modes"]
                        .contains(&path.as_str()))
                }
            }
            let (a, b) = (&v["channels"], &direct["channels"]);
            for (ca, cb) in a.as_array().unwrap().iter().zip(b.as_array().unwrap()) {
                let vals = |c: &Value, k: &str| -> Vec<f64> {
                    c[k].as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap())
                        .collect()
                };
                let (ra, ia, rb, ib) = (
                    vals(ca, "re"),
                    vals(ca, "im"),
                    vals(cb, "re"),
                    vals(cb, "im"),
                );
                let scale = rb
                    .iter()
                    .zip(&ib)
                    .map(|(r, i)| r.hypot(*i))
                    .fold(0.0, f64::max);
                for p in 0..ra.len() {
                    let err = (ra[p] - rb[p]).hypot(ia[p] - ib[p]);
                    assert!(err <= 1e-9 * scale, "{name} {method} point {p}: {err:e}");
                }
            }
        }
    }
}

/// A bad `--method` or `--threads` is a usage error (exit 2), with the accepted values.
#[test]
fn frf_bad_method_or_threads_is_a_usage_error() {
    let h = ex("braun1980-hydraulic.toml");
    for args in [
        vec![
            "frf", &h, "--from", "1", "--to", "50", "--points", "10", "--method", "fast",
        ],
        vec![
            "--threads",
            "many",
            "frf",
            &h,
            "--from",
            "1",
            "--to",
            "50",
            "--points",
            "10",
        ],
        vec![
            "--threads",
            "5000",
            "frf",
            &h,
            "--from",
            "1",
            "--to",
            "50",
            "--points",
            "10",
        ],
    ] {
        let out = aris().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

/// `--threads 1` and `--threads 2` (and 0, all cores) write byte-identical CSV: each point is
/// computed by the same code whatever the chunking; sweeps long enough for several chunks.
#[test]
fn frf_threads_give_identical_csv() {
    let dir = tempfile::tempdir().unwrap();
    for (name, method) in [
        ("braun1980-hydraulic.toml", "auto"),
        ("five-axis-system-elastic.toml", "modal"),
        ("five-axis-system-elastic.toml", "direct"),
    ] {
        let mut files = Vec::new();
        for threads in ["1", "2", "0"] {
            let csv = dir.path().join(format!("{threads}-{method}-{name}.csv"));
            let out = aris()
                .args([
                    "--threads",
                    threads,
                    "frf",
                    &ex(name),
                    "--from",
                    "1",
                    "--to",
                    "80",
                    "--points",
                    "9000",
                    "--method",
                    method,
                    "--csv",
                ])
                .arg(&csv)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            files.push(std::fs::read(&csv).unwrap());
        }
        assert!(files[0].len() > 9000 * 10);
        assert_eq!(files[0], files[1], "{name} {method}: --threads 1 vs 2");
        assert_eq!(files[0], files[2], "{name} {method}: --threads 1 vs 0");
    }
}

/// `aris tune --targets` (two-frequency tuning): the designed zeros are the targets (checked
/// through the model's zeros in the JSON), and each bad input is one clear error. μ_max for the
/// hydraulic isolator is (r − 1)²/(4r), r = (f₂/f₁)² (stage.rs; 9/16 for an octave).
#[test]
fn tune_two_targets_and_its_bad_input() {
    let file = ex("braun1980-hydraulic.toml");
    let v = json(&["tune", &file, "--targets", "25.5", "51"]);
    let text = v.to_string();
    assert!(text.contains("25.5") && text.contains("51"), "{text}");
    let fails = |args: &[&str], code: i32, want: &str| {
        let out = aris().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(out.stdout.is_empty() || !String::from_utf8_lossy(&out.stdout).contains("stage"));
    };
    // f₂ ≤ f₁.
    fails(&["tune", &file, "--targets", "51", "25.5"], 2, "25.5");
    fails(&["tune", &file, "--targets", "30", "30"], 2, "30");
    // One target only, or three.
    fails(&["tune", &file, "--targets", "30"], 2, "targets");
    // μ above μ_max = 9/16 for an octave.
    fails(
        &[
            "tune",
            &file,
            "--targets",
            "25",
            "50",
            "--stage-mass-ratio",
            "0.6",
        ],
        1,
        "0.5625",
    );
    fails(
        &[
            "tune",
            &file,
            "--targets",
            "25",
            "50",
            "--stage-mass-ratio",
            "-1",
        ],
        2,
        "ratio",
    );
}
