//! Datasets 151 (header) and 164 (units).
//!
//! 151: records 1–3 `80A1` model name, description, application that created the database;
//! record 4 `10A1,10A1,3I10` creation date and time, version, subversion, file type; record 5
//! `10A1,10A1` date and time last saved; record 6 `80A1` program that wrote the file; record 7
//! `10A1,10A1` date and time written. 164: record 1 `I10,20A1,I10` units code, description,
//! temperature mode (1 absolute, 2 relative); record 2 `3D25.17` length, force and temperature
//! factors; record 3 `D25.17` temperature offset.

use super::text::{self, Ctx};
use crate::error::{Error, Result};

/// Dataset 151: the file's header.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Uff151 {
    /// Model file name.
    pub model_name: String,
    /// Model file description.
    pub description: String,
    /// Program that created the database.
    pub db_app: String,
    /// Date and time the database was created (`DD-MMM-YY`, `HH:MM:SS`).
    pub created: (String, String),
    /// Version, subversion and file type of the database.
    pub version: (i64, i64, i64),
    /// Date and time the database was last saved.
    pub saved: (String, String),
    /// Program that wrote the file.
    pub program: String,
    /// Date and time the file was written.
    pub written: (String, String),
}

/// Dataset 164: the unit system.
#[derive(Debug, Clone, PartialEq)]
pub struct Uff164 {
    /// Units code (1: SI, metre and newton).
    pub code: i64,
    /// Description (at most 20 characters).
    pub description: String,
    /// Temperature mode: 1 absolute, 2 relative.
    pub temperature_mode: i64,
    /// Length, force and temperature factors (to SI).
    pub factors: [f64; 3],
    /// Temperature offset.
    pub temperature_offset: f64,
}

impl Uff164 {
    /// SI: metre, newton, kelvin.
    pub fn si() -> Self {
        Uff164 {
            code: 1,
            description: "SI: Meter (newton)".into(),
            temperature_mode: 2,
            factors: [1.0, 1.0, 1.0],
            temperature_offset: 273.15,
        }
    }
}

fn pair(l: &[u8]) -> (String, String) {
    let f = text::fixed(l, &[10, 10]);
    (text::text(f[0]), text::text(f[1]))
}

/// Reads dataset 151.
pub(crate) fn read151(body: &[(usize, &[u8])], ctx: Ctx, id: usize) -> Result<Uff151> {
    if body.len() < 7 {
        let line = body.last().map_or(id, |l| l.0) + 1;
        return Err(ctx.truncated(line, format!("record {} (of 7)", body.len() + 1)));
    }
    let (l4, r4) = body[3];
    let f = text::fixed(r4, &[10, 10, 10, 10, 10]);
    let int = |k: usize, what: &str| -> Result<i64> {
        if f[k].trim_ascii().is_empty() {
            return Ok(0);
        }
        text::parse_int(f[k]).ok_or_else(|| {
            ctx.err(
                l4,
                format!("record 4 field {} ({what})", k + 1),
                "an integer",
                f[k],
            )
        })
    };
    Ok(Uff151 {
        model_name: text::text(body[0].1),
        description: text::text(body[1].1),
        db_app: text::text(body[2].1),
        created: (text::text(f[0]), text::text(f[1])),
        version: (
            int(2, "version")?,
            int(3, "subversion")?,
            int(4, "file type")?,
        ),
        saved: pair(body[4].1),
        program: text::text(body[5].1),
        written: pair(body[6].1),
    })
}

/// Reads dataset 164.
pub(crate) fn read164(body: &[(usize, &[u8])], ctx: Ctx, id: usize) -> Result<Uff164> {
    let Some(&(l1, r1)) = body.first() else {
        return Err(ctx.truncated(id + 1, "record 1 (units code)"));
    };
    let f = text::fixed(r1, &[10, 20, 10]);
    let code = text::parse_int(f[0])
        .ok_or_else(|| ctx.err(l1, "record 1 field 1 (units code)", "an integer", f[0]))?;
    let temperature_mode = if f[2].trim_ascii().is_empty() {
        1
    } else {
        text::parse_int(f[2]).ok_or_else(|| {
            ctx.err(
                l1,
                "record 1 field 3 (temperature mode)",
                "an integer",
                f[2],
            )
        })?
    };
    let mut v = Vec::new();
    for &(line, l) in &body[1..] {
        let r = text::reals(l, &[25])
            .map_err(|f| ctx.err(line, "records 2-3 (unit factors)", "a number", &f))?;
        if let Some(x) = r.iter().find(|x| !(x.is_finite())) {
            return Err(ctx.err(
                line,
                "records 2-3 (unit factors)",
                "a finite number",
                x.to_string().as_bytes(),
            ));
        }
        v.extend(r);
    }
    if v.len() != 4 {
        let line = body.last().map_or(id, |l| l.0);
        return Err(Error::UffRead {
            dataset: ctx.dataset,
            line,
            field: "records 2-3 (unit factors)".into(),
            expected: "4 numbers: length, force, temperature, temperature offset".into(),
            found: format!("{} numbers", v.len()),
        });
    }
    Ok(Uff164 {
        code,
        description: text::text(f[1]),
        temperature_mode,
        factors: [v[0], v[1], v[2]],
        temperature_offset: v[3],
    })
}

/// Writes dataset 151.
pub(crate) fn write151(h: &Uff151) -> Result<String> {
    let ds = 151;
    for (what, s, w) in [
        ("model name", &h.model_name, 80),
        ("description", &h.description, 80),
        ("database application", &h.db_app, 80),
        ("creation date", &h.created.0, 10),
        ("creation time", &h.created.1, 10),
        ("saved date", &h.saved.0, 10),
        ("saved time", &h.saved.1, 10),
        ("program", &h.program, 80),
        ("written date", &h.written.0, 10),
        ("written time", &h.written.1, 10),
    ] {
        text::check_text(ds, what, s, w)?;
    }
    for v in [h.version.0, h.version.1, h.version.2] {
        text::check_int(ds, "version", v, 10)?;
    }
    let mut s = String::new();
    text::open(&mut s, 151);
    text::id_line(&mut s, &h.model_name);
    text::id_line(&mut s, &h.description);
    text::id_line(&mut s, &h.db_app);
    text::a_field(&mut s, &h.created.0, 10);
    text::a_field(&mut s, &h.created.1, 10);
    for v in [h.version.0, h.version.1, h.version.2] {
        text::i_field(&mut s, v, 10);
    }
    s.push('\n');
    text::a_field(&mut s, &h.saved.0, 10);
    text::a_field(&mut s, &h.saved.1, 10);
    s.push('\n');
    text::id_line(&mut s, &h.program);
    text::a_field(&mut s, &h.written.0, 10);
    text::a_field(&mut s, &h.written.1, 10);
    s.push('\n');
    text::close(&mut s);
    Ok(s)
}

/// Writes dataset 164 (factors with 17 decimals: exact).
pub(crate) fn write164(u: &Uff164) -> Result<String> {
    let ds = 164;
    text::check_int(ds, "units code", u.code, 10)?;
    text::check_int(ds, "temperature mode", u.temperature_mode, 10)?;
    text::check_text(ds, "description", &u.description, 20)?;
    for v in u.factors.iter().chain([&u.temperature_offset]) {
        text::check_finite(ds, "unit factor", *v)?;
    }
    let mut s = String::new();
    text::open(&mut s, 164);
    text::i_field(&mut s, u.code, 10);
    text::a_field(&mut s, &u.description, 20);
    text::i_field(&mut s, u.temperature_mode, 10);
    s.push('\n');
    for v in u.factors {
        text::e_field_with(&mut s, v, 25, 17, 'D');
    }
    s.push('\n');
    text::e_field_with(&mut s, u.temperature_offset, 25, 17, 'D');
    s.push('\n');
    text::close(&mut s);
    Ok(s)
}
