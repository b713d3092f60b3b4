//! The studio's API without a socket (tower's `oneshot`): every endpoint and every bad
//! request, on a copy of `examples/braun1980-hydraulic.toml` in a temporary directory.
//!
//! References: the tuning the page shows is checked against `aris::tuning::tune` of the file
//! *text* with the value edited (toml_edit, then parsed from scratch: an independent route
//! from `ParameterSpace::model_with`); error texts against `Model::from_toml` of the edited
//! file (the CLI's message); the model file's bytes are compared before and after.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use aris::config::Model;
use aris_serve::{app, AppState};
use axum::body::Body;
use axum::http::{Request, StatusCode};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use tower::ServiceExt;

const EXAMPLE: &str = include_str!("../../../examples/braun1980-hydraulic.toml");

struct Fixture {
    _dir: tempfile::TempDir,
    dir: PathBuf,
    file: PathBuf,
    state: Arc<AppState>,
}

fn fixture() -> Fixture {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().canonicalize().unwrap();
    let file = dir.join("model.toml");
    std::fs::write(&file, EXAMPLE).unwrap();
    let state = Arc::new(AppState::open(&file).unwrap());
    Fixture {
        _dir: d,
        dir,
        file,
        state,
    }
}

async fn call(
    state: &Arc<AppState>,
    method: &str,
    uri: &str,
    body: Option<Vec<u8>>,
) -> (StatusCode, Vec<u8>) {
    let req = Request::builder()
        .method(method)
        .uri(uri)
        .header("content-type", "application/json")
        .body(body.map_or_else(Body::empty, Body::from))
        .unwrap();
    let resp = app(state.clone()).oneshot(req).await.unwrap();
    let status = resp.status();
    let bytes = resp
        .into_body()
        .collect()
        .await
        .unwrap()
        .to_bytes()
        .to_vec();
    (status, bytes)
}

async fn post(state: &Arc<AppState>, uri: &str, body: Value) -> (StatusCode, Value) {
    let (s, b) = call(state, "POST", uri, Some(serde_json::to_vec(&body).unwrap())).await;
    (s, serde_json::from_slice(&b).unwrap_or(Value::Null))
}

async fn get(state: &Arc<AppState>, uri: &str) -> (StatusCode, Value) {
    let (s, b) = call(state, "GET", uri, None).await;
    (s, serde_json::from_slice(&b).unwrap_or(Value::Null))
}

/// The file's text with `isolator.m_d` set, parsed from scratch and tuned.
fn tune_edited(m_d: f64) -> f64 {
    let text =
        aris_serve::edit::set_toml_values(EXAMPLE, &[("isolator.m_d".into(), m_d)], "t").unwrap();
    let model = Model::from_toml(&text).unwrap();
    aris::tuning::tune(&model, None).unwrap()[0]
        .model_hz()
        .unwrap()
}

fn line_of(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(key))
        .unwrap()
        + 1
}

#[tokio::test]
async fn page_and_assets() {
    let f = fixture();
    let (s, b) = call(&f.state, "GET", "/", None).await;
    assert_eq!(s, StatusCode::OK);
    let html = String::from_utf8(b).unwrap();
    assert!(html.contains("aris studio") && html.contains("/assets/uPlot.iife.min.js"));
    for a in [
        "uPlot.iife.min.js",
        "uPlot.min.css",
        "studio.js",
        "studio.css",
    ] {
        let (s, b) = call(&f.state, "GET", &format!("/assets/{a}"), None).await;
        assert_eq!(s, StatusCode::OK, "{a}");
        assert!(!b.is_empty());
    }
    // Assets come from the binary only: no path reaches the file system.
    for bad in [
        "/assets/nope.js",
        "/assets/..%2F..%2Fetc%2Fpasswd",
        "/assets/../model.toml",
        "/model.toml",
        "/api/nothing",
    ] {
        let (s, _) = call(&f.state, "GET", bad, None).await;
        assert_eq!(s, StatusCode::NOT_FOUND, "{bad}");
    }
}

#[tokio::test]
async fn model_lists_parameters_with_ranges() {
    let f = fixture();
    let (s, m) = get(&f.state, "/api/model").await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(m["kind"], "rig");
    let p = m["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["path"] == "isolator.m_d")
        .unwrap();
    assert_eq!(p["value"], 1.27);
    assert_eq!(p["unit"], "kg");
    // The number field's limits are the library's physical range for kg.
    let kg = aris::config::PhysicalRange::ALL
        .iter()
        .find(|r| r.unit == "kg")
        .unwrap();
    assert_eq!(p["range"]["min"], kg.min);
    assert_eq!(p["range"]["max"], kg.max);
    let sl = p["range"]["slider"].as_array().unwrap();
    assert!(sl[0].as_f64().unwrap() < 1.27 && sl[1].as_f64().unwrap() > 1.27);
    // k_p = 0 in the file: no slider (a log scale does not reach 0).
    let kp = m["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["path"] == "isolator.k_p")
        .unwrap();
    assert!(kp["range"]["slider"].is_null());
    assert_eq!(m["rotor_from_file"], false);
    let (s, st) = get(&f.state, "/api/status").await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(st["version"], 1);
    assert!(st["error"].is_null());
}

#[tokio::test]
async fn evaluate_matches_the_library_on_the_edited_file() {
    let f = fixture();
    for m_d in [1.27, 1.5, 0.9] {
        let (s, e) = post(
            &f.state,
            "/api/evaluate",
            json!({ "values": { "isolator.m_d": m_d } }),
        )
        .await;
        assert_eq!(s, StatusCode::OK, "{e}");
        let got = e["tuning"][0]["model_hz"].as_f64().unwrap();
        let want = tune_edited(m_d);
        // Same library computation on the same numbers by two routes: equal to rounding.
        assert!(
            (got / want - 1.0).abs() < 1e-12,
            "m_d {m_d}: page {got}, tune {want}"
        );
        assert_eq!(e["values"]["isolator.m_d"], m_d);
        // The sweep: 2000 points, its deepest point at the antiresonance (within the grid's
        // spacing: 2000 log points over 120:1 are 0.24 % apart).
        let fs: Vec<f64> = serde_json::from_value(e["frf"]["frequencies_hz"].clone()).unwrap();
        let mag: Vec<f64> = serde_json::from_value(e["frf"]["magnitude"].clone()).unwrap();
        assert_eq!(fs.len(), 2000);
        assert_eq!(mag.len(), 2000);
        let (i_min, _) =
            mag.iter().enumerate().fold(
                (0, f64::INFINITY),
                |b, (i, &v)| if v < b.1 { (i, v) } else { b },
            );
        assert!(
            (fs[i_min] / got - 1.0).abs() < 5e-3,
            "notch at {} Hz, f_a {got}",
            fs[i_min]
        );
        // The resonance is the transmissibility's peak below the notch.
        let res = e["resonance"]["frequency_hz"].as_f64().unwrap();
        assert!(res < got && e["resonance"]["peak"].as_f64().unwrap() > 1.0);
        // Rotor harmonics of the assumed 4-blade rotor at 383 rpm.
        assert_eq!(e["harmonics"][0]["label"], "4Ω");
        assert!(
            (e["harmonics"][0]["frequency_hz"].as_f64().unwrap() - 4.0 * 383.0 / 60.0).abs()
                < 1e-12
        );
        // Equations with their numbers, and Eq. (5) / (6) values = the library's closed forms.
        let eqs = e["tuning"][0]["equations"].as_array().unwrap();
        assert!(eqs
            .iter()
            .any(|q| q.as_str().unwrap().starts_with("Eq. (5)")));
        assert!(eqs
            .iter()
            .any(|q| q.as_str().unwrap().starts_with("Eq. (6)")));
        // Time history: every channel as long as its time axis.
        let th = &e["time"]["Ok"];
        let n = th["t"].as_array().unwrap().len();
        assert!(n > 100);
        for c in th["channels"].as_array().unwrap() {
            assert_eq!(c["samples"].as_array().unwrap().len(), n, "{}", c["name"]);
        }
        assert!(e["timing"]["frf_ms"].as_f64().unwrap() >= 0.0);
    }
}

#[tokio::test]
async fn a_value_outside_its_range_is_422_with_the_cli_text() {
    let f = fixture();
    let before = std::fs::read(&f.file).unwrap();
    for bad in [-1.0, 1e12, 0.0] {
        let (s, e) = post(
            &f.state,
            "/api/evaluate",
            json!({ "values": { "isolator.m_d": bad } }),
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{bad}: {e}");
        // The message is the library's for the edited file (what `aris tune` prints after
        // `FILE:LINE:COL: `), located at the line of m_d.
        let text = aris_serve::edit::set_toml_values(EXAMPLE, &[("isolator.m_d".into(), bad)], "t")
            .unwrap();
        let want = Model::from_toml(&text).unwrap_err().to_string();
        let fe = &e["file_error"];
        assert_eq!(fe["message"], want.as_str());
        assert_eq!(fe["key"], "isolator.m_d");
        let line = line_of(EXAMPLE, "m_d =");
        assert_eq!(fe["line"], line);
        let err = e["error"].as_str().unwrap();
        assert!(
            err.starts_with(&format!("{}:{line}:", f.file.display())),
            "{err}"
        );
        assert!(err.contains(&want) && err.contains("m_d = 1.27"), "{err}");
    }
    // The server keeps serving.
    let (s, _) = post(&f.state, "/api/evaluate", json!({})).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(std::fs::read(&f.file).unwrap(), before);
}

#[tokio::test]
async fn bad_requests_are_4xx_with_a_message() {
    let f = fixture();
    // A non-number.
    let (s, e) = post(
        &f.state,
        "/api/evaluate",
        json!({ "values": { "isolator.m_d": "abc" } }),
    )
    .await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
    assert!(
        e["error"].as_str().unwrap().contains("is not a number"),
        "{e}"
    );
    // An unknown path: the library's message, closest names first.
    let (s, e) = post(
        &f.state,
        "/api/evaluate",
        json!({ "values": { "isolator.m_dd": 1.0 } }),
    )
    .await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
    let space = aris::params::ParameterSpace::from_toml(EXAMPLE).unwrap();
    assert_eq!(
        e["error"],
        space
            .index("isolator.m_dd")
            .unwrap_err()
            .to_string()
            .as_str()
    );
    assert!(e["error"].as_str().unwrap().contains("isolator.m_d"));
    // Malformed JSON, an unknown field, a bad sweep, a bad rotor.
    let (s, b) = call(
        &f.state,
        "POST",
        "/api/evaluate",
        Some(b"{not json".to_vec()),
    )
    .await;
    assert_eq!(
        s,
        StatusCode::BAD_REQUEST,
        "{}",
        String::from_utf8_lossy(&b)
    );
    for body in [
        json!({ "valuez": {} }),
        json!({ "points": 1 }),
        json!({ "points": 1_000_000 }),
        json!({ "from_hz": 50.0, "to_hz": 10.0 }),
        json!({ "blades": 0 }),
        json!({ "rpm": -5.0 }),
    ] {
        let (s, e) = post(&f.state, "/api/evaluate", body.clone()).await;
        assert_eq!(s, StatusCode::BAD_REQUEST, "{body}: {e}");
        assert!(!e["error"].as_str().unwrap().is_empty());
    }
    // A body not declared JSON (what a form of another site could send): 415, nothing saved.
    for uri in ["/api/evaluate", "/api/save"] {
        let req = Request::builder()
            .method("POST")
            .uri(uri)
            .header("content-type", "text/plain")
            .body(Body::from(r#"{"name": "x.toml"}"#))
            .unwrap();
        let resp = app(f.state.clone()).oneshot(req).await.unwrap();
        assert_eq!(resp.status(), StatusCode::UNSUPPORTED_MEDIA_TYPE, "{uri}");
    }
    assert!(!f.dir.join("x.toml").exists());
    // An oversized body: 413, and the server goes on.
    let big = format!(
        "{{\"values\": {{}}, \"pad\": \"{}\"}}",
        "x".repeat(100 * 1024)
    );
    let (s, _) = call(&f.state, "POST", "/api/evaluate", Some(big.into_bytes())).await;
    assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE);
    let (s, _) = call(&f.state, "POST", "/api/save", Some(vec![b' '; 70 * 1024])).await;
    assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE);
    let (s, _) = post(&f.state, "/api/evaluate", json!({})).await;
    assert_eq!(s, StatusCode::OK);
}

#[tokio::test]
async fn save_as_writes_a_copy_beside_the_model_only() {
    let f = fixture();
    let before = std::fs::read(&f.file).unwrap();
    let outside = tempfile::tempdir().unwrap();
    let outside_file = outside.path().join("x.toml");
    #[cfg(unix)]
    std::os::unix::fs::symlink(&outside_file, f.dir.join("link.toml")).unwrap();
    let names = [
        "../x.toml".to_string(),
        outside_file.display().to_string(),
        "sub/x.toml".into(),
        "..".into(),
        "".into(),
        ".hidden.toml".into(),
        "model.toml".into(),
        "link.toml".into(),
    ];
    for name in &names {
        let (s, e) = post(
            &f.state,
            "/api/save",
            json!({ "name": name, "values": { "isolator.m_d": 1.5 } }),
        )
        .await;
        assert_eq!(s, StatusCode::FORBIDDEN, "{name}: {e}");
        assert!(!e["error"].as_str().unwrap().is_empty());
    }
    assert!(!outside_file.exists());
    let (s, e) = post(
        &f.state,
        "/api/save",
        json!({ "name": "copy.txt", "values": {} }),
    )
    .await;
    assert_eq!(s, StatusCode::BAD_REQUEST, "{e}");
    // Invalid values are not written.
    let (s, _) = post(
        &f.state,
        "/api/save",
        json!({ "name": "bad.toml", "values": { "isolator.m_d": -1.0 } }),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(!f.dir.join("bad.toml").exists());
    // A good save: the copy keeps the comments, marks the change, and tunes as the page said.
    let (s, e) = post(
        &f.state,
        "/api/save",
        json!({ "name": "copy.toml", "values": { "isolator.m_d": 1.5 } }),
    )
    .await;
    assert_eq!(s, StatusCode::OK, "{e}");
    assert_eq!(e["changed"], 1);
    let copy = std::fs::read_to_string(f.dir.join("copy.toml")).unwrap();
    assert!(copy.contains("# Braun (1980), Table 2, right column"));
    assert!(
        copy.contains("m_d = 1.5  # studio: was 1.27; pendulum mass M_D, kg (Table 2)"),
        "{copy}"
    );
    let model = Model::from_toml(&copy).unwrap();
    let hz = aris::tuning::tune(&model, None).unwrap()[0]
        .model_hz()
        .unwrap();
    assert!((hz / tune_edited(1.5) - 1.0).abs() < 1e-12);
    // The same name again: refused unless asked; asked: replaced.
    let (s, _) = post(
        &f.state,
        "/api/save",
        json!({ "name": "copy.toml", "values": {} }),
    )
    .await;
    assert_eq!(s, StatusCode::FORBIDDEN);
    let (s, _) = post(
        &f.state,
        "/api/save",
        json!({ "name": "copy.toml", "values": { "isolator.m_d": 1.6 }, "overwrite": true }),
    )
    .await;
    assert_eq!(s, StatusCode::OK);
    assert!(std::fs::read_to_string(f.dir.join("copy.toml"))
        .unwrap()
        .contains("m_d = 1.6"));
    assert_eq!(
        std::fs::read(&f.file).unwrap(),
        before,
        "the model file is untouched"
    );
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

#[tokio::test]
async fn an_edited_file_reloads_and_an_invalid_one_shows_its_error_until_fixed() {
    let f = fixture();
    // An edit on disk: m_d = 1.4 (different length, so the change is seen whatever the
    // file system's time resolution).
    write(&f.file, &EXAMPLE.replace("m_d = 1.27 ", "m_d = 1.4  "));
    assert!(f.state.refresh());
    let (_, st) = get(&f.state, "/api/status").await;
    assert_eq!(st["version"], 2);
    let (s, e) = post(&f.state, "/api/evaluate", json!({})).await;
    assert_eq!(s, StatusCode::OK);
    assert!((e["tuning"][0]["model_hz"].as_f64().unwrap() / tune_edited(1.4) - 1.0).abs() < 1e-12);
    // Invalid: a negative stiffness. The status names file, key and line; evaluate is 409.
    let broken = EXAMPLE.replace("k_s = 2.0e3", "k_s = -2.0e3");
    write(&f.file, &broken);
    assert!(f.state.refresh());
    let (_, st) = get(&f.state, "/api/status").await;
    let fe = &st["error"];
    assert_eq!(fe["key"], "isolator.k_s");
    assert_eq!(fe["line"], line_of(&broken, "k_s ="));
    assert_eq!(
        fe["message"],
        Model::from_toml(&broken).unwrap_err().to_string().as_str()
    );
    assert!(fe["text"]
        .as_str()
        .unwrap()
        .starts_with(&format!("{}:", f.file.display())));
    let (s, e) = post(&f.state, "/api/evaluate", json!({})).await;
    assert_eq!(s, StatusCode::CONFLICT);
    assert_eq!(e["file_error"]["key"], "isolator.k_s");
    let (s, _) = get(&f.state, "/api/model").await;
    assert_eq!(s, StatusCode::CONFLICT);
    // A syntax error: located too.
    write(&f.file, &EXAMPLE.replace("m_d = 1.27", "m_d = = 1.27"));
    assert!(f.state.refresh());
    let (_, st) = get(&f.state, "/api/status").await;
    assert_eq!(st["error"]["line"], line_of(EXAMPLE, "m_d ="));
    // Unchanged file: no reload.
    assert!(!f.state.refresh());
    // Fixed: served again.
    write(&f.file, EXAMPLE);
    assert!(f.state.refresh());
    let (_, st) = get(&f.state, "/api/status").await;
    assert!(st["error"].is_null());
    assert_eq!(st["version"], 5);
    let (s, _) = post(&f.state, "/api/evaluate", json!({})).await;
    assert_eq!(s, StatusCode::OK);
}

/// Server time per evaluation (no assertion on time: printed for the README, run with
/// `--nocapture`). The medians of 15 requests, each a different pendulum mass as a slider
/// sends them, and the result still equal to the edited file's tuning.
#[tokio::test]
async fn server_time_per_request() {
    let f = fixture();
    let mut parts: Vec<[f64; 4]> = Vec::new();
    for k in 0..15 {
        let m_d = 1.0 + 0.02 * k as f64;
        let (s, e) = post(
            &f.state,
            "/api/evaluate",
            json!({ "values": { "isolator.m_d": m_d } }),
        )
        .await;
        assert_eq!(s, StatusCode::OK);
        assert!(
            (e["tuning"][0]["model_hz"].as_f64().unwrap() / tune_edited(m_d) - 1.0).abs() < 1e-12
        );
        let t = &e["timing"];
        let g = |k: &str| t[k].as_f64().unwrap();
        parts.push([
            g("total_ms"),
            g("frf_ms"),
            g("tuning_ms") + g("marks_ms"),
            g("time_ms"),
        ]);
    }
    let median = |j: usize| {
        let mut v: Vec<f64> = parts.iter().map(|p| p[j]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "server time per request (median of 15, this build): total {:.2} ms; 2000-point sweep {:.2} ms; tuning + marks {:.2} ms; time history {:.2} ms",
        median(0),
        median(1),
        median(2),
        median(3)
    );
}

/// Every example file (rig, two-frequency, generic, matrices, systems) is served: its model
/// view lists its parameters and an evaluation with no changes succeeds, the tuning equal to
/// `aris::tuning::tune` of the file. Served in place (nothing is written).
#[tokio::test]
async fn every_example_is_served() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let state = Arc::new(AppState::open(&path).unwrap());
        let (s, m) = get(&state, "/api/model").await;
        assert_eq!(s, StatusCode::OK, "{}: {m}", path.display());
        assert!(
            !m["parameters"].as_array().unwrap().is_empty(),
            "{}",
            path.display()
        );
        let (s, e) = post(&state, "/api/evaluate", json!({})).await;
        assert_eq!(s, StatusCode::OK, "{}: {e}", path.display());
        let space = state.loaded().space.unwrap();
        let tunings = match space.base().kind {
            aris::config::Kind::Generic => vec![],
            _ => aris::tuning::tune(space.base(), None).unwrap(),
        };
        assert_eq!(e["tuning"].as_array().unwrap().len(), tunings.len());
        for (t, v) in tunings.iter().zip(e["tuning"].as_array().unwrap()) {
            // JSON text to f64 may be 1 ulp off without serde_json's float_roundtrip.
            match (v["model_hz"].as_f64(), t.model_hz()) {
                (Some(a), Some(b)) => assert!(
                    (a / b - 1.0).abs() < 1e-15,
                    "{}: {a} vs {b}",
                    path.display()
                ),
                (a, b) => assert_eq!(a, b, "{}", path.display()),
            }
        }
        assert_eq!(e["frf"]["magnitude"].as_array().unwrap().len(), 2000);
        seen += 1;
    }
    assert!(seen >= 8, "{seen} examples");
}

/// DNS rebinding: a page on another site that resolves its own name to 127.0.0.1 sends that
/// name as `Host`; the studio answers 403 to it (page and API alike) and serves the names a
/// user types (`localhost`, an IP address, with or without a port).
#[tokio::test]
async fn only_localhost_or_an_ip_address_as_host() {
    let f = fixture();
    let with_host = |uri: &str, host: &str| {
        Request::builder()
            .method("GET")
            .uri(uri)
            .header("host", host)
            .body(Body::empty())
            .unwrap()
    };
    for host in [
        "localhost",
        "localhost:8080",
        "LOCALHOST.:8080",
        "127.0.0.1:43210",
        "192.168.1.20:8080",
        "[::1]:8080",
        "[::1]",
    ] {
        for uri in ["/", "/api/model"] {
            let resp = app(f.state.clone())
                .oneshot(with_host(uri, host))
                .await
                .unwrap();
            assert_eq!(resp.status(), StatusCode::OK, "{host} {uri}");
        }
    }
    for host in [
        "evil.example",
        "evil.example:8080",
        "localhost.evil.example",
        "127.0.0.1.nip.io:8080",
        "[::1]:x",
        "localhost:99999",
        "",
    ] {
        for uri in ["/", "/api/model", "/api/status"] {
            let resp = app(f.state.clone())
                .oneshot(with_host(uri, host))
                .await
                .unwrap();
            assert_eq!(resp.status(), StatusCode::FORBIDDEN, "{host:?} {uri}");
        }
    }
    assert!(aris_serve::host_allowed("127.0.0.1"));
    assert!(!aris_serve::host_allowed("127.0.0.1:"));
}
