//! Lines, fields and numbers of the UFF's fixed-column text, and the error builder.
//!
//! Reading is byte-based (no slicing of `str` at byte offsets, so no panics on non-ASCII
//! text). A numeric record is read by whitespace when every token is a number (free-format
//! writers) and otherwise by the format's fixed column widths (Fortran writers whose fields
//! touch, e.g. `-1.23456E+00-2.34567E+00`).

use crate::error::Error;

/// A position in the file's bytes, counting lines (1-based).
pub(crate) struct Lines<'a> {
    src: &'a [u8],
    pos: usize,
    /// The number of the line that starts at `pos`.
    line: usize,
}

impl<'a> Lines<'a> {
    pub(crate) fn new(src: &'a [u8]) -> Self {
        Lines {
            src,
            pos: 0,
            line: 1,
        }
    }

    /// The next line without its `\n` / `\r\n`, and its number; `None` at the end.
    pub(crate) fn next_line(&mut self) -> Option<(usize, &'a [u8])> {
        if self.pos >= self.src.len() {
            return None;
        }
        let rest = &self.src[self.pos..];
        let (body, used) = match rest.iter().position(|&b| b == b'\n') {
            Some(i) => (&rest[..i], i + 1),
            None => (rest, rest.len()),
        };
        let body = body.strip_suffix(b"\r").unwrap_or(body);
        let n = self.line;
        self.pos += used;
        self.line += 1;
        Some((n, body))
    }

    /// The number of the line that starts at the current position.
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    /// The next `n` raw bytes (binary data), counting the line breaks inside them.
    pub(crate) fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let bytes = self.src.get(self.pos..end)?;
        self.pos = end;
        self.line += bytes.iter().filter(|&&b| b == b'\n').count();
        Some(bytes)
    }

    /// Bytes left.
    pub(crate) fn remaining(&self) -> usize {
        self.src.len() - self.pos
    }

    /// Skips `\r` and `\n` bytes (a line break some writers put after binary data).
    pub(crate) fn skip_breaks(&mut self) {
        while let Some(&b) = self.src.get(self.pos) {
            match b {
                b'\n' => self.line += 1,
                b'\r' => {}
                _ => break,
            }
            self.pos += 1;
        }
    }
}

/// Whether a line is the `    -1` delimiter of a dataset.
pub(crate) fn is_marker(line: &[u8]) -> bool {
    line.trim_ascii() == b"-1"
}

/// Error context: the dataset being read.
#[derive(Clone, Copy)]
pub(crate) struct Ctx {
    pub(crate) dataset: Option<u32>,
}

impl Ctx {
    pub(crate) fn err(
        &self,
        line: usize,
        field: impl Into<String>,
        expected: impl Into<String>,
        found: &[u8],
    ) -> Error {
        Error::UffRead {
            dataset: self.dataset,
            line,
            field: field.into(),
            expected: expected.into(),
            found: shown(found),
        }
    }

    /// The dataset ended (its `-1` marker or the file) before `what`.
    pub(crate) fn truncated(&self, line: usize, what: impl Into<String>) -> Error {
        Error::UffRead {
            dataset: self.dataset,
            line,
            field: what.into(),
            expected: "more data (the dataset ends too early: truncated file?)".into(),
            found: "the end of the dataset".into(),
        }
    }
}

/// Up to 40 characters of raw text, for an error message.
pub(crate) fn shown(b: &[u8]) -> String {
    let s = String::from_utf8_lossy(b);
    let t = s.trim();
    if t.is_empty() {
        return "a blank field".into();
    }
    let mut out: String = t.chars().take(40).collect();
    if t.chars().count() > 40 {
        out.push('…');
    }
    format!("`{out}`")
}

/// Text of a fixed-column field, trailing and leading blanks removed (lossy for non-UTF-8).
pub(crate) fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b.trim_ascii()).into_owned()
}

/// The fields of a line cut at the given widths (a field past the end of the line is empty).
/// Columns count characters when the line is UTF-8 with non-ASCII text (pyuff writes
/// `%-10s` of a UTF-8 name so), bytes otherwise.
pub(crate) fn fixed<'a>(line: &'a [u8], widths: &[usize]) -> Vec<&'a [u8]> {
    let chars: Option<Vec<usize>> = match std::str::from_utf8(line) {
        Ok(s) if !s.is_ascii() => Some(s.char_indices().map(|(i, _)| i).collect()),
        _ => None,
    };
    // Byte offset of column `c`.
    let at = |c: usize| match &chars {
        Some(b) => b.get(c).copied().unwrap_or(line.len()),
        None => c.min(line.len()),
    };
    let mut out = Vec::with_capacity(widths.len());
    let mut col = 0usize;
    for &w in widths {
        out.push(&line[at(col)..at(col + w)]);
        col += w;
    }
    out
}

/// A real number as Fortran writes it: `1.5E+00`, `1.5D+00`, `1.5e0`, `1.5-100` (exponent
/// without its letter). Returns `None` for text that is not a number; non-finite values are
/// returned (the caller refuses them with its field named).
pub(crate) fn parse_real(b: &[u8]) -> Option<f64> {
    let t = std::str::from_utf8(b.trim_ascii()).ok()?;
    if t.is_empty() || t.len() > 64 {
        return None;
    }
    let t: String = t
        .chars()
        .map(|c| if c == 'D' || c == 'd' { 'E' } else { c })
        .collect();
    if let Ok(v) = t.parse::<f64>() {
        // Rust accepts "inf"/"nan" words: let them through as non-finite (refused later).
        return Some(v);
    }
    // `1.234-100`: an exponent sign after a digit with no letter before it.
    let bytes = t.as_bytes();
    let k = (1..bytes.len()).rev().find(|&i| {
        matches!(bytes[i], b'+' | b'-') && (bytes[i - 1].is_ascii_digit() || bytes[i - 1] == b'.')
    })?;
    let fixed = format!("{}E{}", &t[..k], &t[k..]);
    fixed.parse::<f64>().ok()
}

/// An integer field; blank is `None`, like text that is not an integer.
pub(crate) fn parse_int(b: &[u8]) -> Option<i64> {
    let t = std::str::from_utf8(b.trim_ascii()).ok()?;
    t.parse::<i64>().ok()
}

/// The numbers of one data line: by whitespace if every token is a number, else cut at the
/// repeating `widths` (blank fields at the end of the line are not values). `Err` holds the
/// offending field.
pub(crate) fn reals(line: &[u8], widths: &[usize]) -> Result<Vec<f64>, Vec<u8>> {
    let tokens: Vec<&[u8]> = line
        .split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
        .collect();
    let by_space: Option<Vec<f64>> = tokens.iter().map(|t| parse_real(t)).collect();
    if let Some(v) = by_space {
        return Ok(v);
    }
    let mut out = Vec::new();
    let mut at = 0usize;
    let mut k = 0usize;
    let body = trim_end(line);
    while at < body.len() {
        let w = widths[k % widths.len()];
        let e = (at + w).min(body.len());
        let f = &body[at..e];
        match parse_real(f) {
            Some(v) => out.push(v),
            None => return Err(f.to_vec()),
        }
        at += w;
        k += 1;
    }
    Ok(out)
}

/// The integers of a numeric header record (whitespace first, then fixed widths).
pub(crate) fn ints(line: &[u8], width: usize) -> Result<Vec<i64>, Vec<u8>> {
    let tokens: Vec<&[u8]> = line
        .split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
        .collect();
    if let Some(v) = tokens
        .iter()
        .map(|t| parse_int(t))
        .collect::<Option<Vec<_>>>()
    {
        return Ok(v);
    }
    let body = trim_end(line);
    body.chunks(width)
        .map(|f| parse_int(f).ok_or_else(|| f.to_vec()))
        .collect()
}

fn trim_end(b: &[u8]) -> &[u8] {
    let n = b
        .iter()
        .rposition(|c| !c.is_ascii_whitespace())
        .map_or(0, |i| i + 1);
    &b[..n]
}

// ---- writing -------------------------------------------------------------------------------

/// `x` in E notation right-aligned in `width` columns with at least one blank before it, with
/// as many decimals (at most `max_dec`) as fit: `%13.6e`-like, exponent of two or more digits.
pub(crate) fn e_field(out: &mut String, x: f64, width: usize, max_dec: usize) {
    e_field_with(out, x, width, max_dec, 'e');
}

/// As [`e_field`] with the exponent letter given (`D` for Fortran double precision).
pub(crate) fn e_field_with(out: &mut String, x: f64, width: usize, max_dec: usize, letter: char) {
    for dec in (0..=max_dec).rev() {
        let s = e_text(x, dec, letter);
        if s.len() < width || dec == 0 {
            for _ in s.len()..width {
                out.push(' ');
            }
            out.push_str(&s);
            return;
        }
    }
}

fn e_text(x: f64, dec: usize, letter: char) -> String {
    let s = format!("{x:.dec$e}");
    let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
    let e: i32 = e.parse().unwrap_or(0);
    let sign = if e < 0 { '-' } else { '+' };
    format!("{m}{letter}{sign}{:02}", e.unsigned_abs())
}

/// An integer right-aligned in `width` columns.
pub(crate) fn i_field(out: &mut String, v: i64, width: usize) {
    let s = v.to_string();
    for _ in s.len()..width {
        out.push(' ');
    }
    out.push_str(&s);
}

/// Whether `v` fits an integer field of `width` columns.
pub(crate) fn fits_int(v: i64, width: usize) -> bool {
    v.to_string().len() <= width
}

/// Text left-aligned and blank-padded to `width` columns (already checked by [`check_text`]).
pub(crate) fn a_field(out: &mut String, s: &str, width: usize) {
    out.push_str(s);
    for _ in s.len()..width {
        out.push(' ');
    }
}

/// A text field may be written: printable ASCII, at most `width` characters.
pub(crate) fn check_text(dataset: u32, field: &str, s: &str, width: usize) -> crate::Result<()> {
    if !s.bytes().all(|b| (0x20..0x7f).contains(&b)) {
        return Err(Error::UffWrite {
            dataset,
            field: field.into(),
            expected: format!("printable ASCII text (the format has 80A1 records), not {s:?}"),
        });
    }
    if s.len() > width {
        return Err(Error::UffWrite {
            dataset,
            field: field.into(),
            expected: format!("at most {width} characters, not {} ({s:?})", s.len()),
        });
    }
    Ok(())
}

/// A number may be written: finite.
pub(crate) fn check_finite(dataset: u32, field: &str, v: f64) -> crate::Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::UffWrite {
            dataset,
            field: field.into(),
            expected: format!("a finite number, not {v}"),
        })
    }
}

/// An integer may be written in `width` columns.
pub(crate) fn check_int(dataset: u32, field: &str, v: i64, width: usize) -> crate::Result<()> {
    if fits_int(v, width) {
        Ok(())
    } else {
        Err(Error::UffWrite {
            dataset,
            field: field.into(),
            expected: format!("an integer of at most {width} characters, not {v}"),
        })
    }
}

/// The two-line opening of a dataset: `    -1` and the identifier record, padded to 80.
pub(crate) fn open(out: &mut String, number: u32) {
    out.push_str("    -1\n");
    let mut id = String::new();
    i_field(&mut id, i64::from(number), 6);
    a_field(out, &id, 80);
    out.push('\n');
}

/// The closing `    -1`.
pub(crate) fn close(out: &mut String) {
    out.push_str("    -1\n");
}

/// A text record of 80 columns (ID lines): the text, or `NONE` when empty.
pub(crate) fn id_line(out: &mut String, s: &str) {
    a_field(out, if s.is_empty() { "NONE" } else { s }, 80);
    out.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn e_fields_keep_a_blank_and_round_trip() {
        for &(x, w, d) in &[
            (1.0f64, 13usize, 6usize),
            (-1.234_567_89, 13, 6),
            (9.999_999_9e99, 13, 6),
            (-1.5e-300, 13, 6),
            (std::f64::consts::PI, 20, 13),
            (-std::f64::consts::PI * 1e-120, 20, 13),
            (1.0 / 3.0, 25, 17),
        ] {
            let mut s = String::new();
            e_field(&mut s, x, w, d);
            assert_eq!(s.len(), w, "{s:?}");
            assert!(s.starts_with(' '), "{s:?}");
            let back = parse_real(s.as_bytes()).unwrap();
            assert!((back - x).abs() <= x.abs() * 5.0 * 10f64.powi(-(d as i32 - 1)));
        }
        let mut s = String::new();
        e_field(&mut s, 1.0 / 3.0, 25, 17);
        assert_eq!(parse_real(s.as_bytes()), Some(1.0 / 3.0), "D25.17 is exact");
    }

    #[test]
    fn fortran_numbers() {
        assert_eq!(parse_real(b" 1.5D+02"), Some(150.0));
        assert_eq!(parse_real(b"-2.5-100"), Some(-2.5e-100));
        assert_eq!(parse_real(b"1.5+3"), Some(1.5e3));
        assert_eq!(parse_real(b" abc"), None);
        assert!(parse_real(b"NaN").unwrap().is_nan());
        assert_eq!(
            reals(b" 1.00000E+00-2.00000E+00", &[12]).unwrap(),
            vec![1.0, -2.0]
        );
        assert_eq!(reals(b"1 2   3", &[13]).unwrap(), vec![1.0, 2.0, 3.0]);
    }
}
