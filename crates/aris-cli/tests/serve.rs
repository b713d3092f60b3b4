//! `aris serve` through the real binary: a missing file exits 2; on `--port 0` it prints the
//! bound port, answers on 127.0.0.1 (the page and `/api/status`), refuses an out-of-range
//! value with the CLI's text, and stops on Ctrl-C (SIGINT) with the model file untouched.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn aris() -> Command {
    Command::new(assert_cmd::cargo::cargo_bin("aris"))
}

fn http(port: u16, request: &str) -> String {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).unwrap();
    out
}

#[test]
fn serve_a_missing_file_exits_2() {
    let out = aris()
        .args(["serve", "no/such/model.toml", "--port", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no/such/model.toml") && err.contains("cannot read the model file"),
        "{err}"
    );
}

#[test]
fn serve_prints_its_port_and_answers() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("model.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/braun1980-hydraulic.toml"
    ))
    .unwrap();
    std::fs::write(&file, &text).unwrap();
    let mut child = aris()
        .arg("serve")
        .arg(&file)
        .args(["--port", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(
        line.starts_with("aris studio at http://127.0.0.1:"),
        "{line}"
    );
    let port: u16 = line
        .split("(port ")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap()
        .parse()
        .unwrap();

    let page = http(
        port,
        &format!("GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"),
    );
    assert!(
        page.starts_with("HTTP/1.1 200") && page.contains("aris studio"),
        "{page}"
    );
    let status = http(
        port,
        &format!("GET /api/status HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"),
    );
    assert!(
        status.contains("\"version\":1") && status.contains("\"error\":null"),
        "{status}"
    );
    // A DNS-rebinding page sends its own name as the host: refused over the socket too.
    let rebound = http(
        port,
        "GET /api/model HTTP/1.1\r\nHost: evil.example:80\r\nConnection: close\r\n\r\n",
    );
    assert!(rebound.starts_with("HTTP/1.1 403"), "{rebound}");

    // The CLI's own message for the same value in a file.
    let body = r#"{"values":{"isolator.m_d":-1}}"#;
    let resp = http(
        port,
        &format!("POST /api/evaluate HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}", body.len()),
    );
    assert!(resp.starts_with("HTTP/1.1 422"), "{resp}");
    let edited = dir.path().join("edited.toml");
    std::fs::write(&edited, text.replace("m_d = 1.27 ", "m_d = -1   ")).unwrap();
    let cli = aris().arg("tune").arg(&edited).output().unwrap();
    assert_eq!(cli.status.code(), Some(2));
    let cli_err = String::from_utf8_lossy(&cli.stderr);
    let cli_first = cli_err.lines().next().unwrap();
    let located = &cli_first[cli_first.find(".toml:").unwrap() + 5..];
    let v: serde_json::Value =
        serde_json::from_str(resp.split("\r\n\r\n").nth(1).unwrap()).unwrap();
    let page_first = v["error"]
        .as_str()
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert!(
        page_first.ends_with(located),
        "page: {page_first}\ncli: {located}"
    );

    // Ctrl-C (SIGINT) stops it gracefully: exit 0.
    let t = Instant::now();
    interrupt(child.id());
    let st = child.wait().unwrap();
    assert!(st.success(), "{st:?}");
    assert!(t.elapsed() < Duration::from_secs(20));
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        text,
        "the model file is untouched"
    );
}

fn interrupt(pid: u32) {
    let _ = Command::new("kill")
        .arg("-INT")
        .arg(pid.to_string())
        .status();
}
