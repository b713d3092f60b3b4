//! Running one case with a wall-clock bound, and shrinking a failing input.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use crate::oracle::{check_model_text_with, Options, OracleFailure, Report};

/// Runs the oracle on `text` in its own thread. A panic is the failure `panic`, and no answer
/// within `timeout` the failure `timeout` (the thread is then left running: Rust cannot stop
/// it; the process's exit does).
pub fn check_with_timeout(
    text: &str,
    opts: Options,
    timeout: Duration,
) -> Result<Report, OracleFailure> {
    let (tx, rx) = mpsc::channel();
    let owned = text.to_string();
    let spawned = std::thread::Builder::new()
        .name("aris-fuzz-case".into())
        .spawn(move || {
            let r = std::panic::catch_unwind(|| check_model_text_with(&owned, &opts));
            let _ = tx.send(r);
        });
    if let Err(e) = spawned {
        return Err(OracleFailure {
            check: "harness",
            detail: format!("cannot start a thread: {e}"),
        });
    }
    match rx.recv_timeout(timeout) {
        Ok(Ok(r)) => r,
        Ok(Err(payload)) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "(non-string panic payload)".into());
            Err(OracleFailure {
                check: "panic",
                detail: msg,
            })
        }
        Err(mpsc::RecvTimeoutError::Timeout) => Err(OracleFailure {
            check: "timeout",
            detail: format!("no answer within {:.1} s", timeout.as_secs_f64()),
        }),
        Err(mpsc::RecvTimeoutError::Disconnected) => Err(OracleFailure {
            check: "panic",
            detail: "the case's thread ended without an answer".into(),
        }),
    }
}

/// Drops comment and blank lines and trailing comments (where the line has no `#` inside a
/// string).
pub fn strip_comments(text: &str) -> String {
    let mut out = String::new();
    for l in text.lines() {
        let t = l.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let code = match l.find('#') {
            Some(i) if l[..i].matches('"').count() % 2 == 0 => l[..i].trim_end(),
            _ => l,
        };
        out.push_str(code);
        out.push('\n');
    }
    out
}

/// Shrinks a failing input by deleting lines while `still_fails` holds, within `budget`.
pub fn minimize(text: &str, budget: Duration, still_fails: impl Fn(&str) -> bool) -> String {
    let start = Instant::now();
    let mut cur = strip_comments(text);
    if !still_fails(&cur) {
        cur = text.to_string();
    }
    loop {
        let lines: Vec<&str> = cur.lines().collect();
        // Candidate deletions: whole tables first (header to next header), then lines.
        let headers: Vec<usize> = (0..lines.len())
            .filter(|&i| lines[i].trim_start().starts_with('['))
            .collect();
        let mut spans: Vec<(usize, usize)> = headers
            .iter()
            .enumerate()
            .map(|(k, &h)| (h, headers.get(k + 1).copied().unwrap_or(lines.len())))
            .collect();
        spans.extend((0..lines.len()).rev().map(|i| (i, i + 1)));
        let mut shrunk = false;
        for (a, b) in spans {
            if start.elapsed() > budget {
                return cur;
            }
            let cand: String = lines
                .iter()
                .enumerate()
                .filter(|&(j, _)| j < a || j >= b)
                .map(|(_, l)| format!("{l}\n"))
                .collect();
            if still_fails(&cand) {
                cur = cand;
                shrunk = true;
                break;
            }
        }
        if !shrunk {
            return cur;
        }
    }
}
