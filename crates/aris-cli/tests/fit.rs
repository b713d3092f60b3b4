//! `aris fit`: bad measured input is one clear error (exit 2); `--write` round trip.

use assert_cmd::Command;
use std::path::{Path, PathBuf};

fn ex(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

fn aris() -> Command {
    Command::cargo_bin("aris").unwrap()
}

fn fails(args: &[&str], want: &str) {
    let out = aris().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(want), "wanted `{want}` in: {err}");
}

fn csv(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn bad_measured_input_is_one_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let m = ex("braun1980-hydraulic.toml");
    let m = m.to_str().unwrap();
    let good = "freq_hz,re,im\n10,1,0\n20,2,0\n30,0.5,0.1\n40,0.2,0.1\n";
    let f = csv(d.path(), "good.csv", good);
    fails(
        &[
            "fit",
            m,
            &f,
            "--param",
            "isolator.k_d",
            "--band",
            "100",
            "200",
        ],
        "measured frequencies inside it",
    );
    fails(&["fit", m, &f, "--param", "isolator.kd"], "isolator.k_d");
    let f2 = csv(d.path(), "dec.csv", "freq_hz,re,im\n10,1,0\n5,2,0\n");
    fails(
        &["fit", m, &f2, "--param", "isolator.k_d"],
        "dec.csv:3: frequencies not increasing",
    );
    let f3 = csv(
        d.path(),
        "nan.csv",
        "freq_hz,mag,phase_deg\n10,1,0\n20,NaN,0\n",
    );
    fails(&["fit", m, &f3, "--param", "isolator.k_d"], "nan.csv:3");
    let f4 = csv(d.path(), "hdr.csv", "f,re,im\n10,1,0\n");
    fails(
        &["fit", m, &f4, "--param", "isolator.k_d"],
        "no `freq_hz` column",
    );
    let f5 = csv(d.path(), "few.csv", "freq_hz,re,im\n10,1,0\n");
    fails(
        &[
            "fit",
            m,
            &f5,
            "--param",
            "isolator.k_d",
            "--param",
            "isolator.m_d",
        ],
        "at least as many points as parameters",
    );
}

#[test]
fn write_round_trip_keeps_comments_and_tunes() {
    let d = tempfile::tempdir().unwrap();
    let m = ex("braun1980-hydraulic.toml");
    let uff = d.path().join("m.uff");
    aris()
        .args([
            "frf",
            m.to_str().unwrap(),
            "--from",
            "5",
            "--to",
            "80",
            "--points",
            "150",
            "--log",
            "--uff",
        ])
        .arg(&uff)
        .assert()
        .success();
    let src = std::fs::read_to_string(&m).unwrap();
    let start = src
        .replace("k_d = 1.5508e6", "k_d = 1.8e6")
        .replace("m_d = 1.27 ", "m_d = 1.1  ");
    let sp = d.path().join("start.toml");
    std::fs::write(&sp, &start).unwrap();
    let out = d.path().join("fitted.toml");
    let o = aris()
        .args(["--json", "fit"])
        .arg(&sp)
        .arg(&uff)
        .args([
            "--param",
            "isolator.k_d",
            "--param",
            "isolator.m_d",
            "--param",
            "isolator.zeta_tot",
            "--write",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["converged"], true);
    let k = v["parameters"][0]["value"].as_f64().unwrap();
    assert!((k / 1.5508e6 - 1.0).abs() < 1e-5, "{k}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("# fitted: was 1.8e6; N/m, ASSUMED"), "{text}");
    assert!(text.contains("# Braun (1980), Table 2"), "comments kept");
    aris().arg("tune").arg(&out).assert().success();
}

#[test]
fn uff_dataset_choice_and_a_short_budget() {
    let d = tempfile::tempdir().unwrap();
    let m = ex("braun1980-hydraulic.toml");
    let uff = d.path().join("m.uff");
    aris()
        .args([
            "frf",
            m.to_str().unwrap(),
            "--from",
            "5",
            "--to",
            "80",
            "--points",
            "60",
            "--log",
            "--uff",
        ])
        .arg(&uff)
        .assert()
        .success();
    let (m, u) = (m.to_str().unwrap(), uff.to_str().unwrap());
    fails(
        &["fit", m, u, "--param", "isolator.k_d", "--dataset", "3"],
        "--dataset 3",
    );
    let src = std::fs::read_to_string(ex("braun1980-hydraulic.toml")).unwrap();
    let sp = d.path().join("start.toml");
    std::fs::write(&sp, src.replace("m_d = 1.27 ", "m_d = 1.9  ")).unwrap();
    let o = aris()
        .args([
            "fit",
            sp.to_str().unwrap(),
            u,
            "--param",
            "isolator.m_d",
            "--max-evaluations",
            "1",
        ])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("NOT CONVERGED"), "{out}");
}
