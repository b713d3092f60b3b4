//! Fast writers for the large outputs: `frf --csv`, `time --csv` and `frf --json`.
//!
//! A million frequency points is tens of megabytes of text; formatting one `String` per field
//! (as `format!` does) took half of a CSV run. Here every number is formatted by `ryu` (the
//! shortest text that parses back to the same f64: full precision, nothing lost) into one
//! reused byte buffer, which is handed to the (buffered) writer in 64 KiB pieces. Nothing holds
//! the whole text: memory stays the size of the result arrays.
//!
//! The JSON writer produces byte for byte the layout of `serde_json::to_writer_pretty` (two
//! spaces, one array element per line, keys in the order given), which the tests check, so
//! `--json` output keeps its shape and its numbers exactly.

use std::io::{self, Write};

use aris::frf::C64;

/// Bytes collected before they are handed to the writer.
const CHUNK: usize = 1 << 16;

/// A byte buffer in front of a writer, with a float formatter.
struct Out<'a> {
    w: &'a mut dyn Write,
    buf: Vec<u8>,
    ryu: ryu::Buffer,
}

impl<'a> Out<'a> {
    fn new(w: &'a mut dyn Write) -> Self {
        Out {
            w,
            buf: Vec::with_capacity(CHUNK + 256),
            ryu: ryu::Buffer::new(),
        }
    }

    fn bytes(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }

    /// A finite number in shortest round-trip form, with the exponent's sign written out
    /// (`1e+16`, `2.5e-7`), as serde_json writes it.
    fn finite(&mut self, x: f64) {
        let s = self.ryu.format_finite(x).as_bytes();
        match s.iter().position(|&b| b == b'e') {
            Some(e) if s.get(e + 1) != Some(&b'-') => {
                self.buf.extend_from_slice(&s[..=e]);
                self.buf.push(b'+');
                self.buf.extend_from_slice(&s[e + 1..]);
            }
            _ => self.buf.extend_from_slice(s),
        }
    }

    /// A JSON number; `null` if not finite, as serde_json writes it (the library returns
    /// finite values only).
    fn num(&mut self, x: f64) {
        if x.is_finite() {
            self.finite(x);
        } else {
            self.buf.extend_from_slice(b"null");
        }
    }

    /// A CSV number; a non-finite one as Rust prints it (`inf`, `-inf`, `NaN`), which parses
    /// back.
    fn csv_num(&mut self, x: f64) {
        if x.is_finite() {
            self.finite(x);
        } else {
            self.buf.extend_from_slice(x.to_string().as_bytes());
        }
    }

    /// Hands the buffer to the writer once it holds a chunk.
    fn maybe_flush(&mut self) -> io::Result<()> {
        if self.buf.len() >= CHUNK {
            self.w.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    fn finish(mut self) -> io::Result<()> {
        self.w.write_all(&self.buf)?;
        self.buf.clear();
        Ok(())
    }
}

/// A CSV header field, quoted when it must be (as the csv crate's `QuoteStyle::Necessary`).
fn csv_field(out: &mut Out, name: &str) {
    if name.contains([',', '"', '\n', '\r']) {
        out.bytes(b"\"");
        out.bytes(name.replace('"', "\"\"").as_bytes());
        out.bytes(b"\"");
    } else {
        out.bytes(name.as_bytes());
    }
}

fn csv_header(out: &mut Out, names: &[String]) {
    for (k, n) in names.iter().enumerate() {
        if k > 0 {
            out.bytes(b",");
        }
        csv_field(out, n);
    }
    out.bytes(b"\n");
}

/// `aris frf --csv`: `freq_hz`, then `<channel>_mag,<channel>_phase_deg` per channel, one row
/// per frequency.
pub fn frf_csv(
    w: &mut dyn Write,
    freqs: &[f64],
    channels: &[&str],
    mags: &[Vec<f64>],
    phases: &[Vec<f64>],
) -> io::Result<()> {
    let mut out = Out::new(w);
    let mut header = vec!["freq_hz".to_string()];
    for c in channels {
        header.push(format!("{c}_mag"));
        header.push(format!("{c}_phase_deg"));
    }
    csv_header(&mut out, &header);
    for (n, &f) in freqs.iter().enumerate() {
        out.csv_num(f);
        for (m, p) in mags.iter().zip(phases) {
            out.bytes(b",");
            out.csv_num(m[n]);
            out.bytes(b",");
            out.csv_num(p[n]);
        }
        out.bytes(b"\n");
        out.maybe_flush()?;
    }
    out.finish()
}

/// `aris time --csv`: `t_s`, then one column per channel, one row per sample.
pub fn time_csv(
    w: &mut dyn Write,
    t: &[f64],
    channels: &[&str],
    samples: &[&[f64]],
) -> io::Result<()> {
    let mut out = Out::new(w);
    let mut header = vec!["t_s".to_string()];
    header.extend(channels.iter().map(|c| c.to_string()));
    csv_header(&mut out, &header);
    for (n, &tn) in t.iter().enumerate() {
        out.csv_num(tn);
        for s in samples {
            out.bytes(b",");
            out.csv_num(s[n]);
        }
        out.bytes(b"\n");
        out.maybe_flush()?;
    }
    out.finish()
}

/// One channel of `aris frf --json`.
pub struct FrfJsonChannel<'a> {
    /// Output name.
    pub name: &'a str,
    /// Unit of the output per unit input.
    pub unit: &'a str,
    /// Complex values H.
    pub values: &'a [C64],
    /// |H|.
    pub magnitude: &'a [f64],
    /// Unwrapped arg H, degrees.
    pub phase_deg: &'a [f64],
}

/// The document `aris frf --json` prints: `{channels: [{im, magnitude, name, phase_deg, re,
/// unit}], file, frequencies_hz, input, [method,] written}`.
pub struct FrfJson<'a> {
    /// The channels.
    pub channels: &'a [FrfJsonChannel<'a>],
    /// The model file.
    pub file: &'a str,
    /// Frequencies, Hz.
    pub frequencies_hz: &'a [f64],
    /// The input's name.
    pub input: &'a str,
    /// Which path computed the response (`"method"`), when the library says.
    pub method: Option<&'a aris::frf::MethodUsed>,
    /// Files written in this run.
    pub written: &'a [String],
}

/// Pretty-JSON writer state: indentation and whether a container has had an element.
struct Json<'a> {
    out: Out<'a>,
    depth: usize,
    first: bool,
}

impl<'a> Json<'a> {
    fn new(w: &'a mut dyn Write) -> Self {
        Json {
            out: Out::new(w),
            depth: 0,
            first: true,
        }
    }

    fn indent(&mut self) {
        for _ in 0..self.depth {
            self.out.bytes(b"  ");
        }
    }

    /// Starts the next element of the open container: comma, newline, indentation.
    fn next(&mut self) {
        if self.first {
            self.out.bytes(b"\n");
        } else {
            self.out.bytes(b",\n");
        }
        self.first = false;
        self.indent();
    }

    fn open(&mut self, c: u8) {
        self.out.bytes(&[c]);
        self.depth += 1;
        self.first = true;
    }

    fn close(&mut self, c: u8) {
        self.depth -= 1;
        if !self.first {
            self.out.bytes(b"\n");
            self.indent();
        }
        self.out.bytes(&[c]);
        self.first = false;
    }

    fn key(&mut self, k: &str) {
        self.next();
        self.string(k);
        self.out.bytes(b": ");
    }

    fn string(&mut self, s: &str) {
        let quoted = serde_json::to_string(s).expect("a string always serialises");
        self.out.bytes(quoted.as_bytes());
    }

    fn numbers(&mut self, xs: impl Iterator<Item = f64>) -> io::Result<()> {
        self.open(b'[');
        for x in xs {
            self.next();
            self.out.num(x);
            self.out.maybe_flush()?;
        }
        self.close(b']');
        Ok(())
    }

    fn strings(&mut self, xs: &[String]) {
        self.open(b'[');
        for x in xs {
            self.next();
            self.string(x);
        }
        self.close(b']');
    }
}

/// Streams `aris frf --json` (and a final newline) in serde_json's pretty layout.
pub fn frf_json(w: &mut dyn Write, doc: &FrfJson) -> io::Result<()> {
    let mut j = Json::new(w);
    j.open(b'{');
    j.key("channels");
    j.open(b'[');
    for c in doc.channels {
        j.next();
        j.open(b'{');
        j.key("im");
        j.numbers(c.values.iter().map(|v| v.im))?;
        j.key("magnitude");
        j.numbers(c.magnitude.iter().copied())?;
        j.key("name");
        j.string(c.name);
        j.key("phase_deg");
        j.numbers(c.phase_deg.iter().copied())?;
        j.key("re");
        j.numbers(c.values.iter().map(|v| v.re))?;
        j.key("unit");
        j.string(c.unit);
        j.close(b'}');
    }
    j.close(b']');
    j.key("file");
    j.string(doc.file);
    j.key("frequencies_hz");
    j.numbers(doc.frequencies_hz.iter().copied())?;
    j.key("input");
    j.string(doc.input);
    if let Some(m) = doc.method {
        j.key("method");
        j.open(b'{');
        j.key("path");
        j.string(m.path.as_str());
        j.key("reason");
        j.string(&m.reason);
        j.close(b'}');
    }
    j.key("written");
    j.strings(doc.written);
    j.close(b'}');
    j.out.bytes(b"\n");
    j.out.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same document through serde_json's own pretty printer: the reference layout.
    #[derive(serde::Serialize)]
    struct RefDoc<'a> {
        channels: Vec<RefChannel<'a>>,
        file: &'a str,
        frequencies_hz: &'a [f64],
        input: &'a str,
        #[serde(skip_serializing_if = "Option::is_none")]
        method: Option<&'a aris::frf::MethodUsed>,
        written: &'a [String],
    }

    #[derive(serde::Serialize)]
    struct RefChannel<'a> {
        im: Vec<f64>,
        magnitude: &'a [f64],
        name: &'a str,
        phase_deg: &'a [f64],
        re: Vec<f64>,
        unit: &'a str,
    }

    /// Awkward values: signed zero, subnormal, extremes, integers, long mantissas.
    fn values() -> Vec<f64> {
        vec![
            0.0,
            -0.0,
            1.0,
            -2.5,
            0.1,
            1.0 / 3.0,
            6.02214076e23,
            -1.602176634e-19,
            f64::MIN_POSITIVE / 8.0,
            f64::MAX,
            1e16,
            123456789.0,
            std::f64::consts::PI * 1e-7,
        ]
    }

    fn check_json(method: Option<&aris::frf::MethodUsed>, written: &[String]) {
        let f = values();
        let vals: Vec<C64> = f
            .iter()
            .zip(f.iter().rev())
            .map(|(&a, &b)| C64::new(a, b))
            .collect();
        let mag: Vec<f64> = vals.iter().map(|v| v.norm()).collect();
        let ph: Vec<f64> = f.iter().map(|x| x * 7.0).collect();
        let names = ["x \"quoted\" ü", "a2"];
        let channels: Vec<FrfJsonChannel> = names
            .iter()
            .map(|n| FrfJsonChannel {
                name: n,
                unit: "m/s²/N",
                values: &vals,
                magnitude: &mag,
                phase_deg: &ph,
            })
            .collect();
        let doc = FrfJson {
            channels: &channels,
            file: "dir/model \\ file.toml",
            frequencies_hz: &f,
            input: "f1",
            method,
            written,
        };
        let mut ours = Vec::new();
        frf_json(&mut ours, &doc).unwrap();
        let reference = RefDoc {
            channels: names
                .iter()
                .map(|n| RefChannel {
                    im: vals.iter().map(|v| v.im).collect(),
                    magnitude: &mag,
                    name: n,
                    phase_deg: &ph,
                    re: vals.iter().map(|v| v.re).collect(),
                    unit: "m/s²/N",
                })
                .collect(),
            file: "dir/model \\ file.toml",
            frequencies_hz: &f,
            input: "f1",
            method,
            written,
        };
        let mut theirs = serde_json::to_vec_pretty(&reference).unwrap();
        theirs.push(b'\n');
        assert_eq!(
            String::from_utf8(ours).unwrap(),
            String::from_utf8(theirs).unwrap()
        );
    }

    /// Checked against serde_json's pretty printer, byte for byte.
    #[test]
    fn frf_json_is_serde_pretty_layout() {
        check_json(None, &[]);
        let m = aris::frf::MethodUsed {
            path: aris::frf::Path::Modal,
            reason: "a \"quoted\" reason".into(),
        };
        check_json(Some(&m), &["out.csv".into(), "p.svg".into()]);
    }

    fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
        let mut lines = text.lines();
        let header = lines.next().unwrap().split(',').map(String::from).collect();
        let rows = lines
            .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
            .collect();
        (header, rows)
    }

    /// Every number parses back to the same f64 (shortest round-trip form).
    #[test]
    fn csv_round_trips_exactly() {
        let f = values();
        let m: Vec<f64> = f.iter().map(|x| x.abs() * 3.7).collect();
        let p: Vec<f64> = f.iter().map(|x| -x / 11.0).collect();
        let mut buf = Vec::new();
        frf_csv(
            &mut buf,
            &f,
            &["h"],
            std::slice::from_ref(&m),
            std::slice::from_ref(&p),
        )
        .unwrap();
        let (header, rows) = parse_csv(std::str::from_utf8(&buf).unwrap());
        assert_eq!(header, ["freq_hz", "h_mag", "h_phase_deg"]);
        for (n, row) in rows.iter().enumerate() {
            assert_eq!(row[0].to_bits(), f[n].to_bits());
            assert_eq!(row[1].to_bits(), m[n].to_bits());
            assert_eq!(row[2].to_bits(), p[n].to_bits());
        }
        let mut buf = Vec::new();
        time_csv(&mut buf, &f, &["y"], &[&p]).unwrap();
        let (header, rows) = parse_csv(std::str::from_utf8(&buf).unwrap());
        assert_eq!(header, ["t_s", "y"]);
        assert!(rows
            .iter()
            .zip(f.iter().zip(&p))
            .all(|(r, (a, b))| r[0].to_bits() == a.to_bits() && r[1].to_bits() == b.to_bits()));
    }

    /// Header names that need quoting are quoted as the csv crate quotes them.
    #[test]
    fn csv_header_quoting_matches_csv_crate() {
        let names = ["plain", "with,comma", "with\"quote"];
        let mut ours = Vec::new();
        time_csv(&mut ours, &[1.0], &names, &[&[2.0], &[3.0], &[4.0]]).unwrap();
        let mut theirs = csv::Writer::from_writer(Vec::new());
        theirs
            .write_record(["t_s", "plain", "with,comma", "with\"quote"])
            .unwrap();
        theirs.write_record(["1.0", "2.0", "3.0", "4.0"]).unwrap();
        assert_eq!(ours, theirs.into_inner().unwrap());
    }

    /// A long output is handed to the writer in pieces and arrives whole.
    #[test]
    fn long_output_arrives_whole() {
        let t: Vec<f64> = (0..100_000).map(|k| k as f64 * 1e-4).collect();
        let y: Vec<f64> = t.iter().map(|x| (x * 7.0).sin()).collect();
        let mut buf = Vec::new();
        time_csv(&mut buf, &t, &["y"], &[&y]).unwrap();
        let (_, rows) = parse_csv(std::str::from_utf8(&buf).unwrap());
        assert_eq!(rows.len(), t.len());
        assert_eq!(rows[99_999][1].to_bits(), y[99_999].to_bits());
    }
}
