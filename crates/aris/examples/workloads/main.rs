//! Runs the benchmark workloads on the engine and prints timings and check values as JSON.
//!
//! ```text
//! cargo run --release -p aris --example workloads -- [--smoke] [--only NAME,NAME]
//!     [--budget SECONDS] [--cost-vs-n MAX_EXPONENT] [--json OUT.json] [--reps N] [--no-into]
//! ```
//!
//! Each workload loads its model file (`bench/models/n<N>.toml`, or `$ARIS_BENCH_MODELS`),
//! then times only the engine call (parsing and start-up excluded): one warm-up call, then
//! repetitions until about `--budget` seconds (at least 3, at most 31), and reports the
//! median; a call longer than the budget is measured once (that call). Check values (responses at up to 64 evenly spaced points, eigenvalues, zeros, time
//! samples, each with the channel's largest magnitude over the whole run as its scale) let
//! `bench/peers.py` compare every peer against aris. `--cost-vs-n K` adds the 3-coordinate
//! response at 1e2 … 1eK frequencies (cost linear in N). Each FRF workload is also timed into
//! output vectors kept between calls (`timing_eval_into`, "output buffer reused"), beside the
//! fresh-output call that is compared with the peers.

mod entries;

use std::time::Instant;

use entries::{Kind, Workload};
use serde_json::{json, Value};

/// `--reps N`: exactly N timed calls after the warm-up (for CPU-time counts under load).
static FIXED_REPS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// `--no-into`: skip the "output buffer reused" timing.
static NO_INTO: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(f64::total_cmp);
    let n = t.len();
    if n % 2 == 1 {
        t[n / 2]
    } else {
        0.5 * (t[n / 2 - 1] + t[n / 2])
    }
}

/// Median seconds of `f` (after one warm-up call, whose result is returned); with a budget
/// of 0, only that call.
fn time_it<T>(budget: f64, mut f: impl FnMut() -> T) -> (T, Value) {
    let fixed = FIXED_REPS.load(std::sync::atomic::Ordering::Relaxed);
    let t0 = Instant::now();
    let first = f();
    let t_first = t0.elapsed().as_secs_f64();
    if fixed == 0 && (budget <= 0.0 || t_first > budget) {
        // Agreement only (smoke), or a call longer than the budget: the one call.
        return (
            first,
            json!({ "median_s": t_first, "min_s": t_first, "reps": 1, "first_s": t_first }),
        );
    }
    let reps = if fixed > 0 {
        fixed
    } else {
        ((budget / t_first.max(1e-9)) as usize).clamp(3, 31)
    };
    let mut ts = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        let r = f();
        ts.push(t0.elapsed().as_secs_f64());
        drop(r);
    }
    let min = ts.iter().cloned().fold(f64::INFINITY, f64::min);
    let info = json!({ "median_s": median(ts), "min_s": min, "reps": reps, "first_s": t_first });
    (first, info)
}

/// Up to 64 evenly spaced indices of 0..n.
fn picks(n: usize) -> Vec<usize> {
    let k = n.min(64);
    let mut v: Vec<usize> = (0..k)
        .map(|j| if k == 1 { 0 } else { j * (n - 1) / (k - 1) })
        .collect();
    v.dedup();
    v
}

fn run(w: &Workload, budget: f64) -> Result<Value, String> {
    let model = entries::load(w.n)?;
    let lm = &model.linear;
    let err = |e: aris::Error| format!("{}: {e}", w.name);
    let mut out = json!({ "name": w.name, "n": w.n, "size": w.size });
    match w.kind {
        Kind::Frf { all } => {
            let outs = entries::displacement_outputs(lm);
            let outs = if all { outs } else { outs[..1].to_vec() };
            let pairs: Vec<(usize, usize)> = outs.iter().map(|&o| (o, 0)).collect();
            let hz = entries::grid(w.size);
            let (r, t) = time_it(budget, || entries::frf(lm, &pairs, &hz));
            let r = r.map_err(err)?;
            let idx = picks(hz.len());
            out["timing"] = t;
            out["check"] = json!({
                "index": idx,
                "channels": r.channels.iter().map(|c| &c.output).collect::<Vec<_>>(),
                "scale": r.channels.iter().map(|c| c.values.iter().map(|v| v.norm()).fold(0.0, f64::max)).collect::<Vec<_>>(),
                "re": r.channels.iter().map(|c| idx.iter().map(|&k| c.values[k].re).collect::<Vec<_>>()).collect::<Vec<_>>(),
                "im": r.channels.iter().map(|c| idx.iter().map(|&k| c.values[k].im).collect::<Vec<_>>()).collect::<Vec<_>>(),
            });
            out["points_per_s"] =
                json!(w.size as f64 / out["timing"]["median_s"].as_f64().unwrap());
            // Beside it (not the target row): the same call into output vectors kept between
            // calls (`FrfPlan::eval_into`), which faults no fresh pages.
            if NO_INTO.load(std::sync::atomic::Ordering::Relaxed) {
                return Ok(out);
            }
            let mut buf = vec![Vec::new(); pairs.len()];
            let (r2, t2) = time_it(budget, || entries::frf_into(lm, &pairs, &hz, &mut buf));
            r2.map_err(err)?;
            eprintln!(
                "  output buffer reused (eval_into): median {:.4e} s",
                t2["median_s"].as_f64().unwrap()
            );
            out["timing_eval_into"] = t2;
        }
        Kind::Modes => {
            let (r, t) = time_it(budget, || entries::modes(lm));
            let r = r.map_err(err)?;
            out["timing"] = t;
            out["check"] = json!({
                "re": r.modes.iter().map(|m| m.eigenvalue.re).collect::<Vec<_>>(),
                "im": r.modes.iter().map(|m| m.eigenvalue.im).collect::<Vec<_>>(),
                "rigid": r.rigid_body.len(),
            });
        }
        Kind::Zeros => {
            let o = lm.output_index("d_f_z").map_err(err)?;
            let (r, t) = time_it(budget, || entries::zeros(lm, o, 0));
            let r = r.map_err(err)?;
            out["timing"] = t;
            out["check"] = json!({
                "output": "d_f_z",
                "re": r.antiresonances.iter().map(|z| z.s.re).collect::<Vec<_>>(),
                "im": r.antiresonances.iter().map(|z| z.s.im).collect::<Vec<_>>(),
                "real": r.real,
                "at_origin": r.at_origin,
            });
        }
        Kind::Time => {
            let (exc, opts) = entries::time_case(w.size);
            let outs = entries::displacement_outputs(lm);
            let (r, t) = time_it(budget, || entries::time(lm, &exc, &opts, &outs));
            let r = r.map_err(err)?;
            let idx = picks(r.t.len());
            out["timing"] = t;
            out["steps"] = json!(r.t.len());
            out["check"] = json!({
                "index": idx,
                "channels": outs.iter().map(|&o| &lm.outputs()[o].name).collect::<Vec<_>>(),
                "scale": outs.iter().map(|&o| r.outputs[o].iter().fold(0.0_f64, |m, v| m.max(v.abs()))).collect::<Vec<_>>(),
                "y": outs.iter().map(|&o| idx.iter().map(|&k| r.outputs[o][k]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            });
            out["steps_per_s"] =
                json!(r.t.len() as f64 / out["timing"]["median_s"].as_f64().unwrap());
        }
        Kind::Plan => {
            let pairs: Vec<(usize, usize)> = entries::displacement_outputs(lm)
                .into_iter()
                .map(|o| (o, 0))
                .collect();
            let (r, t) = time_it(budget, || entries::plan(lm, &pairs, w.size));
            let r = r.map_err(err)?;
            out["timing"] = t;
            out["check"] = json!({ "path": r.method().path.as_str(), "reason": r.method().reason });
        }
        Kind::Setup => {
            let (r, t) = time_it(budget, || entries::setup(lm));
            let r = r.map_err(err)?;
            out["timing"] = t;
            out["check"] = json!({ "reduced_coordinates": r.m.ncols() });
        }
    }
    Ok(out)
}

fn main() {
    let mut smoke = false;
    let mut only: Option<Vec<String>> = None;
    let mut budget = 3.0;
    let mut cost_vs_n: Option<u32> = None;
    let mut json_out: Option<String> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--smoke" => smoke = true,
            "--only" => only = Some(value().split(',').map(String::from).collect()),
            "--budget" => budget = value().parse().expect("--budget SECONDS"),
            "--cost-vs-n" => cost_vs_n = Some(value().parse().expect("--cost-vs-n EXPONENT")),
            "--json" => json_out = Some(value()),
            "--reps" => FIXED_REPS.store(
                value().parse().expect("--reps N"),
                std::sync::atomic::Ordering::Relaxed,
            ),
            "--no-into" => NO_INTO.store(true, std::sync::atomic::Ordering::Relaxed),
            other => {
                eprintln!("unknown argument {other}; see the source's doc comment");
                std::process::exit(2);
            }
        }
    }
    let mut results = Vec::new();
    let mut failed = false;
    for w in entries::workloads(smoke) {
        if only
            .as_ref()
            .is_some_and(|o| !o.iter().any(|x| x == w.name))
        {
            continue;
        }
        eprintln!("aris: {} (n = {}, size {}) …", w.name, w.n, w.size);
        match run(&w, budget) {
            Ok(v) => {
                eprintln!(
                    "  median {:.4e} s",
                    v["timing"]["median_s"].as_f64().unwrap()
                );
                results.push(v);
            }
            Err(e) => {
                eprintln!("  FAILED: {e}");
                failed = true;
                results.push(json!({ "name": w.name, "n": w.n, "size": w.size, "error": e }));
            }
        }
    }
    let mut cost = Vec::new();
    if let Some(k) = cost_vs_n {
        let model = entries::load(3).expect("n3 model");
        let lm = &model.linear;
        let pairs = [(entries::displacement_outputs(lm)[0], 0)];
        for e in 2..=k {
            let n = 10usize.pow(e);
            let hz = entries::grid(n);
            let (r, t) = time_it(budget, || entries::frf(lm, &pairs, &hz));
            r.expect("cost-vs-n response");
            let s = t["median_s"].as_f64().unwrap();
            eprintln!(
                "aris: cost vs N: N = {n}: {s:.4e} s, {:.3e} points/s",
                n as f64 / s
            );
            cost.push(json!({ "N": n, "median_s": s, "points_per_s": n as f64 / s }));
        }
    }
    let doc = json!({
        "engine": "aris",
        "version": env!("CARGO_PKG_VERSION"),
        "smoke": smoke,
        "budget_s": budget,
        "workloads": results,
        "cost_vs_n": cost,
    });
    let text = serde_json::to_string_pretty(&doc).expect("JSON");
    match json_out.as_deref() {
        None | Some("-") => println!("{text}"),
        Some(path) => std::fs::write(path, text + "\n").expect("write the JSON"),
    }
    if failed {
        std::process::exit(1);
    }
}
