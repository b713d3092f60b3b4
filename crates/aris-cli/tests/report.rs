//! The library's report value against the CLI: its tuning rows are `aris tune --json`'s
//! numbers (bitwise), it serialises to JSON, and `aris report --json` prints the summary that
//! aris-render builds from it.

use std::path::PathBuf;

use assert_cmd::Command;
use serde_json::Value;

fn ex(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

fn tune_json(path: &PathBuf) -> Value {
    let out = Command::cargo_bin("aris")
        .unwrap()
        .args(["--json", "tune"])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn report_json(path: &PathBuf) -> Value {
    let src = std::fs::read_to_string(path).unwrap();
    let model = aris::config::Model::from_toml(&src).unwrap();
    let r = aris::report::Report::build(
        &model,
        &aris::report::ReportOptions {
            file: path.display().to_string(),
            source: Some(src),
        },
    )
    .unwrap();
    // Through text, as a front-end receives it.
    serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap()
}

fn same_tuning(row: &Value, tune: &Value) {
    let a = &tune["antiresonance_hz"];
    assert_eq!(row["name"], tune["name"]);
    assert_eq!(row["isolator_type"], tune["type"]);
    assert_eq!(row["m_d_kg"], tune["m_d_kg"]);
    assert_eq!(row["ratio"], tune["ratio"]);
    assert_eq!(row["k_tot_n_per_m"], tune["k_tot_n_per_m"]);
    assert_eq!(row["model_hz"], a["model"]);
    assert_eq!(row["model_undamped_hz"], a["model_undamped"]);
    assert_eq!(row["exact_hz"][0], a["exact"]);
    assert_eq!(row["simplified_hz"], a["simplified"]);
    assert_eq!(row["exact_equation"], tune["equations"]["exact"]);
    assert_eq!(row["simplified_equation"], tune["equations"]["simplified"]);
    assert_eq!(
        row["zero_damping_ratio"],
        tune["antiresonance_damping_ratio"]
    );
    let sorted = &tune["antiresonances_sorted_hz"];
    assert_eq!(row["model_all_hz"], sorted["model"]);
    assert_eq!(row["model_undamped_all_hz"], sorted["model_undamped"]);
    assert_eq!(row["stage_closed_form_hz"], sorted["one_stage_closed_form"]);
    match &row["variant"] {
        Value::Null => assert!(a["simplified_variant"].is_null()),
        v => assert_eq!(v[1], a["simplified_variant"]),
    }
}

#[test]
fn report_tuning_rows_are_the_tune_command_values() {
    for name in [
        "braun1980-hydraulic.toml",
        "braun1980-mechanical.toml",
        "two-frequency-hydraulic.toml",
    ] {
        let path = ex(name);
        let r = report_json(&path);
        let t = tune_json(&path);
        assert_eq!(r["kind"]["type"], "rig", "{name}");
        same_tuning(&r["kind"]["tuning"], &t["isolators"][0]);
    }
    let path = ex("five-axis-system.toml");
    let r = report_json(&path);
    let t = tune_json(&path);
    let rows = r["kind"]["tunings"].as_array().unwrap();
    let isolators = t["isolators"].as_array().unwrap();
    assert_eq!(rows.len(), isolators.len());
    for (row, iso) in rows.iter().zip(isolators) {
        same_tuning(row, iso);
    }
}

#[test]
fn report_json_prints_the_summary_of_the_library_report() {
    let dir = tempfile::tempdir().unwrap();
    let path = ex("braun1980-hydraulic.toml");
    let out = Command::cargo_bin("aris")
        .unwrap()
        .args(["--json", "report"])
        .arg(&path)
        .arg("-o")
        .arg(dir.path().join("rep"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed: Value = serde_json::from_slice(&out.stdout).unwrap();
    let written: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("rep/summary.json")).unwrap())
            .unwrap();
    assert_eq!(printed, written);
    let r = report_json(&path);
    assert_eq!(printed["antiresonance_hz"], r["kind"]["antiresonance_hz"]);
    assert_eq!(
        printed["isolation_at_antiresonance"]["isolation_efficiency"],
        r["kind"]["at_antiresonance"]["isolation_efficiency"]
    );
    assert_eq!(printed["resonances_hz"], r["kind"]["resonances_hz"]);
}
