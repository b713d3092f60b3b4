//! A structure-aware mutator for model files, driven by a seed.
//!
//! It works on the TOML text line by line, so every mutant is close to a real file and most
//! reach the validator (and many pass it): numeric values are scaled by 10^k (k in −12..12),
//! negated, set to 0, 1e308, 1e-308, `"inf"`, `inf`, `nan`, a documented range bound, …;
//! a line is deleted; a table is duplicated; two keys are swapped; a known key is inserted
//! into a table; a string value is replaced by another the format knows. The same code serves
//! the stable harness (seeds from a counter) and libFuzzer's custom mutator (its seed).

/// splitmix64: small, seedable, good enough to pick mutations.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform(0.0, 1.0) < p
    }

    /// One element of a non-empty slice.
    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// Every key the model-file format knows (README "The model file"), for insertions.
pub const KEYS: &[&str] = &[
    "m_r",
    "m_f",
    "k_air",
    "c_air",
    "k_leaf_r",
    "c_leaf_r",
    "k_leaf_f",
    "c_leaf_f",
    "m_d",
    "i_d",
    "r_d",
    "e",
    "k_d",
    "c_d",
    "k_f",
    "c_f",
    "k_r",
    "c_r",
    "k_t",
    "c_t",
    "a_p",
    "a_s",
    "k_p",
    "k_s",
    "c_s",
    "k_z",
    "c_z",
    "k_v",
    "c_v",
    "zeta_tot",
    "mass",
    "inertia",
    "cg",
    "hub",
    "fixed",
    "hinge_lateral_stiffness",
    "hinge_bending_stiffness",
    "k",
    "c",
    "blades",
    "rpm",
    "amplitudes",
    "phases_deg",
    "frequency_hz",
    "damping_ratio",
    "modal_mass",
    "value",
];

/// String values the format knows, for replacements.
pub const STRINGS: &[&str] = &[
    "\"mechanical\"",
    "\"hydraulic\"",
    "\"strut\"",
    "\"mass\"",
    "\"spring\"",
    "\"damper\"",
    "\"inertia\"",
    "\"displacement\"",
    "\"velocity\"",
    "\"acceleration\"",
    "\"force\"",
    "\"inf\"",
    "\"hub_fz\"",
    "\"hub_mx\"",
    "\"f_r\"",
    "\"\"",
];

/// Values that sit on or beyond the edges of the documented physical ranges, or that break
/// arithmetic.
pub const SPECIAL: &[&str] = &[
    "0.0",
    "-0.0",
    "1e308",
    "1e-308",
    "5e-324",
    "-1.0",
    "\"inf\"",
    "inf",
    "-inf",
    "nan",
    "\"nan\"",
    "\"-inf\"",
    "1e-9",
    "1e9",
    "1e-6",
    "1e15",
    "1e13",
    "1e100",
    "1e-100",
    "0.5",
    "1e3",
    "1e5",
    "1e7",
    "true",
    "[]",
    "[0.0, 0.0, 0.0]",
    "[1e100, 1.0, 1.0]",
    "\"x\"",
];

/// Formats a float as a TOML float.
pub fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x == f64::INFINITY {
        "inf".into()
    } else if x == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        format!("{x:e}")
    }
}

/// A value token found in a line: byte range and its number (if it is one).
#[derive(Debug, Clone, PartialEq)]
struct Token {
    start: usize,
    end: usize,
    value: Option<f64>,
    integer: bool,
}

/// Value tokens of one line: numbers (bare, outside strings and comments) and quoted
/// strings that stand in value position (after `=`, `[` or `,`).
fn tokens(line: &str) -> Vec<Token> {
    let b = line.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut after_eq = false;
    while i < b.len() {
        let c = b[i];
        if c == b'#' {
            break;
        }
        if c == b'=' {
            after_eq = true;
            i += 1;
            continue;
        }
        if c == b'"' {
            let start = i;
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += 1;
            }
            i = (i + 1).min(b.len());
            if after_eq {
                let s = &line[start + 1..(i - 1).max(start + 1)];
                let value = match s {
                    "inf" | "+inf" => Some(f64::INFINITY),
                    "-inf" => Some(f64::NEG_INFINITY),
                    _ => None,
                };
                out.push(Token {
                    start,
                    end: i,
                    value,
                    integer: false,
                });
            }
            continue;
        }
        let word = |c: u8| c.is_ascii_alphanumeric() || matches!(c, b'_' | b'.' | b'+' | b'-');
        if word(c) {
            let start = i;
            while i < b.len() && word(b[i]) {
                i += 1;
            }
            let w = &line[start..i];
            let numeric_start = w
                .bytes()
                .next()
                .is_some_and(|c| c.is_ascii_digit() || matches!(c, b'+' | b'-' | b'.'));
            if after_eq {
                let parsed = match w {
                    "inf" | "+inf" => Some(f64::INFINITY),
                    "-inf" => Some(f64::NEG_INFINITY),
                    "nan" | "+nan" | "-nan" => Some(f64::NAN),
                    _ if numeric_start => w.replace('_', "").parse::<f64>().ok(),
                    _ => None,
                };
                if let Some(v) = parsed {
                    out.push(Token {
                        start,
                        end: i,
                        value: Some(v),
                        integer: !w.contains(['.', 'e', 'E', 'i', 'n']),
                    });
                }
            }
            continue;
        }
        i += 1;
    }
    out
}

/// A replacement for a numeric value.
fn mutate_number(v: f64, integer: bool, rng: &mut Rng) -> String {
    if integer && rng.chance(0.5) {
        let i = v as i64;
        return rng
            .pick(&[
                "0".to_string(),
                "-1".to_string(),
                "65".to_string(),
                "1000000".to_string(),
                i64::MAX.to_string(),
                (i + 1).to_string(),
                (i.saturating_mul(2)).to_string(),
            ])
            .clone();
    }
    match rng.below(4) {
        0 | 1 => {
            let k = rng.below(25) as i32 - 12;
            let v = if v == 0.0 || !v.is_finite() { 1.0 } else { v };
            toml_float(v * 10f64.powi(k))
        }
        2 => {
            if rng.chance(0.5) {
                toml_float(-v)
            } else {
                toml_float(v * rng.uniform(0.5, 2.0))
            }
        }
        _ => rng.pick(SPECIAL).to_string(),
    }
}

fn is_header(line: &str) -> bool {
    line.trim_start().starts_with('[')
}

fn is_key_value(line: &str) -> bool {
    let t = line.trim_start();
    !t.starts_with('#') && !t.starts_with('[') && t.contains('=')
}

/// One mutation of a file's text.
pub fn mutate_once(text: &str, rng: &mut Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        lines.push(String::new());
    }
    let valued: Vec<(usize, Vec<Token>)> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| (i, tokens(l)))
        .filter(|(_, t)| !t.is_empty())
        .collect();
    let headers: Vec<usize> = (0..lines.len()).filter(|&i| is_header(&lines[i])).collect();
    let kvs: Vec<usize> = (0..lines.len())
        .filter(|&i| is_key_value(&lines[i]))
        .collect();
    let op = rng.below(100);
    match op {
        // Numeric (or string) value in place: the most productive mutation.
        0..=59 if !valued.is_empty() => {
            let (li, toks) = rng.pick(&valued).clone();
            let t = rng.pick(&toks).clone();
            let new = match t.value {
                Some(v) => mutate_number(v, t.integer, rng),
                None => rng.pick(STRINGS).to_string(),
            };
            lines[li].replace_range(t.start..t.end, &new);
        }
        60..=69 => {
            let i = rng.below(lines.len());
            lines.remove(i);
        }
        70..=77 if !headers.is_empty() => {
            let h = *rng.pick(&headers);
            let end = headers
                .iter()
                .cloned()
                .find(|&x| x > h)
                .unwrap_or(lines.len());
            let block: Vec<String> = lines[h..end].to_vec();
            if rng.chance(0.5) {
                lines.extend(block);
            } else {
                for (k, l) in block.into_iter().enumerate() {
                    lines.insert(end + k, l);
                }
            }
        }
        78..=84 if kvs.len() >= 2 => {
            let a = *rng.pick(&kvs);
            let b = *rng.pick(&kvs);
            let (ka, va) = lines[a].split_once('=').expect("key = value");
            let (kb, vb) = lines[b].split_once('=').expect("key = value");
            let (na, nb) = (format!("{kb}={va}"), format!("{ka}={vb}"));
            lines[a] = na;
            lines[b] = nb;
        }
        85..=94 => {
            let at = if headers.is_empty() {
                0
            } else {
                *rng.pick(&headers) + 1
            };
            let key = rng.pick(KEYS);
            let value = if rng.chance(0.6) {
                rng.pick(SPECIAL).to_string()
            } else {
                toml_float(10f64.powf(rng.uniform(-12.0, 12.0)))
            };
            lines.insert(at.min(lines.len()), format!("{key} = {value}"));
        }
        _ if !kvs.is_empty() => {
            // Move a key-value line to another table.
            let a = *rng.pick(&kvs);
            let l = lines.remove(a);
            let at = rng.below(lines.len() + 1);
            lines.insert(at, l);
        }
        _ => {
            let i = rng.below(lines.len());
            lines.remove(i);
        }
    }
    let mut out = lines.join("\n");
    out.push('\n');
    out
}

/// `1..=max_mutations` mutations in a row.
pub fn mutate(text: &str, rng: &mut Rng, max_mutations: usize) -> String {
    let n = 1 + rng.below(max_mutations.max(1));
    let mut t = text.to_string();
    for _ in 0..n {
        t = mutate_once(&t, rng);
    }
    t
}

/// A small random generic model (a chain of 1–5 coordinates, some massless, some links
/// rigid), mostly inside the documented physical ranges.
pub fn generic_model(rng: &mut Rng) -> String {
    let n = 1 + rng.below(5);
    let mut s = String::from("title = \"generated\"\n[model]\ncoordinates = [");
    s += &(0..n)
        .map(|i| format!("\"x{i}\""))
        .collect::<Vec<_>>()
        .join(", ");
    s += "]\n";
    let mag = |rng: &mut Rng, lo: f64, hi: f64| toml_float(10f64.powf(rng.uniform(lo, hi)));
    let mut springs = Vec::new();
    for i in 0..n {
        if i == 0 || rng.chance(0.8) {
            let m = mag(rng, -2.0, 3.0);
            s += &format!("[[element]]\nname = \"m{i}\"\nkind = \"mass\"\nvalue = {m}\non = {{ x{i} = 1.0 }}\n");
        }
        let ground = i == 0 && rng.chance(0.7);
        let on = if i == 0 {
            if ground {
                Some("{ x0 = 1.0 }".to_string())
            } else {
                None
            }
        } else {
            Some(format!("{{ x{} = 1.0, x{i} = -1.0 }}", i - 1))
        };
        if let Some(on) = on {
            let k = if rng.chance(0.1) {
                "\"inf\"".to_string()
            } else {
                mag(rng, 1.0, 7.0)
            };
            s += &format!(
                "[[element]]\nname = \"k{i}\"\nkind = \"spring\"\nvalue = {k}\non = {on}\n"
            );
            if k != "\"inf\"" {
                springs.push(format!("k{i}"));
            }
            if rng.chance(0.6) {
                let c = mag(rng, -1.0, 3.0);
                s += &format!(
                    "[[element]]\nname = \"c{i}\"\nkind = \"damper\"\nvalue = {c}\non = {on}\n"
                );
            }
        }
    }
    let fin = rng.below(n);
    s += &format!("[[input]]\nname = \"f\"\non = {{ x{fin} = 1.0 }}\n");
    for (j, q) in ["displacement", "velocity", "acceleration"]
        .iter()
        .enumerate()
    {
        if j == 0 || rng.chance(0.5) {
            let o = rng.below(n);
            s += &format!(
                "[[output]]\nname = \"{q}_{o}\"\nquantity = \"{q}\"\non = {{ x{o} = 1.0 }}\n"
            );
        }
    }
    if let Some(k) = springs.first() {
        if rng.chance(0.5) {
            s += &format!(
                "[[output]]\nname = \"force_{k}\"\nquantity = \"force\"\nelement = \"{k}\"\n"
            );
        }
    }
    s
}

/// The stable harness's case `seed`: its base (an example's file name, or `generated`) and
/// the mutated text. Bases are drawn with weights: 2 for each rig and generic example and for
/// a generated generic model (a fifth of those left unmutated), 1 for each system example,
/// which costs about 300 times as much to check.
pub fn case(seed: u64) -> (String, String) {
    let examples = crate::seeds::EXAMPLES;
    let mut rng = Rng::new(seed);
    let weights: Vec<usize> = examples
        .iter()
        .map(|(n, _)| if n.starts_with("five-axis") { 1 } else { 2 })
        .chain([2])
        .collect();
    let mut pick = rng.below(weights.iter().sum());
    let mut which = 0;
    while pick >= weights[which] {
        pick -= weights[which];
        which += 1;
    }
    let (name, base) = if which == examples.len() {
        ("generated".to_string(), generic_model(&mut rng))
    } else {
        (examples[which].0.to_string(), examples[which].1.to_string())
    };
    if name == "generated" && rng.chance(0.2) {
        return (name, base);
    }
    (name, mutate(&base, &mut rng, 3))
}

/// libFuzzer's custom mutator (`fuzz_mutator!`): mutates the text in `data[..size]` with
/// [`mutate`] seeded by libFuzzer's `seed`, restarting from an example (one of the system
/// examples if `systems_only`) one time in eight or when the input is not UTF-8. Returns the
/// new size; a mutant longer than `max_size` is dropped (the input is left as it was).
pub fn libfuzzer_mutate(
    data: &mut [u8],
    size: usize,
    max_size: usize,
    seed: u32,
    systems_only: bool,
) -> usize {
    let mut rng = Rng::new(seed as u64);
    let bases: Vec<&str> = crate::seeds::EXAMPLES
        .iter()
        .filter(|(n, _)| !systems_only || n.starts_with("five-axis"))
        .map(|(_, t)| *t)
        .collect();
    let current = std::str::from_utf8(&data[..size.min(data.len())]).ok();
    let base: String = match current {
        Some(t) if !t.trim().is_empty() && !rng.chance(0.125) => t.to_string(),
        _ if !systems_only && rng.chance(0.2) => generic_model(&mut rng),
        _ => rng.pick(&bases).to_string(),
    };
    let out = mutate(&base, &mut rng, 3);
    let bytes = out.as_bytes();
    if bytes.len() > max_size.min(data.len()) {
        return size;
    }
    data[..bytes.len()].copy_from_slice(bytes);
    bytes.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_find_values_not_keys_or_names() {
        let t = tokens("on = { x1 = 1.0, x2 = -1e3 } # 5.0");
        let v: Vec<f64> = t.iter().filter_map(|t| t.value).collect();
        assert_eq!(v, vec![1.0, -1e3]);
        let t = tokens("k_v = \"inf\"   # rigid");
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].value, Some(f64::INFINITY));
        assert!(tokens("[[isolator]]").is_empty());
        assert!(tokens("blades = 4")[0].integer);
    }

    #[test]
    fn mutants_differ_and_are_deterministic() {
        let base = crate::seeds::EXAMPLES[0].1;
        let a = mutate(base, &mut Rng::new(7), 3);
        let b = mutate(base, &mut Rng::new(7), 3);
        assert_eq!(a, b);
        let differ = (0..50)
            .filter(|&s| mutate(base, &mut Rng::new(s), 1) != base)
            .count();
        assert!(differ > 40, "{differ} of 50 mutants differ");
    }

    #[test]
    fn generated_models_are_valid() {
        for s in 0..50 {
            let t = generic_model(&mut Rng::new(s));
            aris::config::Model::from_toml(&t).unwrap_or_else(|e| panic!("{e}\n{t}"));
        }
    }
}
