//! Prints the stable harness's case for each seed given (or a file's verdict with `-f FILE`)
//! and the oracle's verdict: `cargo run -p aris-fuzz --example case -- 25 159`.

use aris_fuzz::harness::{check_with_timeout, strip_comments};
use aris_fuzz::mutate::case;
use aris_fuzz::oracle::Options;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut inputs = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "-f" {
            let path = it.next().expect("-f FILE");
            inputs.push((
                path.clone(),
                std::fs::read_to_string(path).expect("readable file"),
            ));
        } else {
            let seed: u64 = a.parse().expect("a seed (integer) or -f FILE");
            let (base, text) = case(seed);
            inputs.push((format!("seed {seed} (base {base})"), strip_comments(&text)));
        }
    }
    for (what, text) in inputs {
        let verdict = check_with_timeout(
            &text,
            Options::default(),
            std::time::Duration::from_secs(
                std::env::var("ARIS_FUZZ_CASE_TIMEOUT")
                    .ok()
                    .and_then(|s| s.parse().ok())
                    .unwrap_or(30),
            ),
        );
        println!("=== {what}\n{text}--- {verdict:?}\n");
    }
}
