//! Throughput of the streamed writers (`src/emit.rs`): 1e6 points of `frf --csv` (one
//! channel), `time --csv` (four channels) and `frf --json`, into memory (so the disk is not
//! measured), beside the earlier csv-crate writer. The bar: ≥ 100 MB/s. `cargo bench -p aris-cli --bench emit`.

#[allow(dead_code)]
#[path = "../src/emit.rs"]
mod emit;

use std::hint::black_box;
use std::time::Duration;

use aris::frf::C64;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const N: usize = 1_000_000;

fn data() -> (Vec<f64>, Vec<C64>, Vec<f64>, Vec<f64>) {
    let f: Vec<f64> = (0..N)
        .map(|k| 1.0 + k as f64 * 1999.0 / (N - 1) as f64)
        .collect();
    let h: Vec<C64> = f
        .iter()
        .map(|x| C64::new(1.0, 0.01 * x) / C64::new(1e4 - x * x, 3.0 * x))
        .collect();
    let m: Vec<f64> = h.iter().map(|v| v.norm()).collect();
    let p: Vec<f64> = h.iter().map(|v| v.arg().to_degrees()).collect();
    (f, h, m, p)
}

fn writers(c: &mut Criterion) {
    let (f, h, m, p) = data();
    let mut g = c.benchmark_group("emit");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    let one_m = std::slice::from_ref(&m);
    let one_p = std::slice::from_ref(&p);
    let mut size = Vec::new();
    emit::frf_csv(&mut size, &f, &["h"], one_m, one_p).unwrap();
    g.throughput(Throughput::Bytes(size.len() as u64));
    g.bench_function("frf_csv_1e6_one_channel", |b| {
        b.iter(|| {
            let mut out = Vec::with_capacity(size.len());
            emit::frf_csv(&mut out, black_box(&f), &["h"], one_m, one_p).unwrap();
            out
        })
    });
    // The earlier writer, for a ratio in the same run: the csv crate with one formatted
    // String per field (`{:.10e}`, `{:.6}`).
    g.bench_function("frf_csv_1e6_one_channel_earlier_format", |b| {
        b.iter(|| {
            let mut w = csv::Writer::from_writer(Vec::with_capacity(size.len()));
            w.write_record(["freq_hz", "h_mag", "h_phase_deg"]).unwrap();
            let mut rec = Vec::with_capacity(3);
            for n in 0..f.len() {
                rec.clear();
                rec.push(format!("{:.10e}", black_box(f[n])));
                rec.push(format!("{:.10e}", m[n]));
                rec.push(format!("{:.6}", p[n]));
                w.write_record(&rec).unwrap();
            }
            w.into_inner().unwrap()
        })
    });
    let ys: Vec<Vec<f64>> = (0..4)
        .map(|k| f.iter().map(|x| (x * k as f64).sin()).collect())
        .collect();
    let cols: Vec<&[f64]> = ys.iter().map(|y| y.as_slice()).collect();
    let names = ["a", "b", "c", "d"];
    let mut size = Vec::new();
    emit::time_csv(&mut size, &f, &names, &cols).unwrap();
    g.throughput(Throughput::Bytes(size.len() as u64));
    g.bench_function("time_csv_1e6_four_channels", |b| {
        b.iter(|| {
            let mut out = Vec::with_capacity(size.len());
            emit::time_csv(&mut out, black_box(&f), &names, &cols).unwrap();
            out
        })
    });
    let ch = [emit::FrfJsonChannel {
        name: "h",
        unit: "m/N",
        values: &h,
        magnitude: &m,
        phase_deg: &p,
    }];
    let doc = emit::FrfJson {
        channels: &ch,
        file: "model.toml",
        frequencies_hz: &f,
        input: "f",
        method: None,
        written: &[],
    };
    let mut size = Vec::new();
    emit::frf_json(&mut size, &doc).unwrap();
    g.throughput(Throughput::Bytes(size.len() as u64));
    g.bench_function("frf_json_1e6_one_channel", |b| {
        b.iter(|| {
            let mut out = Vec::with_capacity(size.len());
            emit::frf_json(&mut out, black_box(&doc)).unwrap();
            out
        })
    });
    g.finish();
}

criterion_group!(benches, writers);
criterion_main!(benches);
