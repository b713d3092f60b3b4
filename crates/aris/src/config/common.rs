//! What every kind of model file shares: a number that may be `"inf"`, a table given once or as
//! an array, the documented physical range of each unit, and the checked read of one spanned
//! value of a table (its key's full name and span in every error). Uses no other part of
//! `config`; every file kind uses it.

use std::fmt;
use std::ops::Range;

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

use crate::error::{Error, Result};

/// A number, or the string `"inf"` for an infinite (rigid) stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Number(pub f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Number;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, or \"inf\" for a rigid stiffness")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Number, E> {
                Ok(Number(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Number, E> {
                match v.trim().to_ascii_lowercase().as_str() {
                    "inf" | "infinity" | "+inf" => Ok(Number(f64::INFINITY)),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// A table given once (`[isolator]`) or as an array of tables (`[[isolator]]`).
#[derive(Debug, Clone, PartialEq)]
pub enum OneOrMany<T> {
    /// `[name]`
    One(T),
    /// `[[name]]`, each with its own span (so that an error names the right table)
    Many(Vec<Spanned<T>>),
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for OneOrMany<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = OneOrMany<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a table or an array of tables")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                map: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                T::deserialize(de::value::MapAccessDeserializer::new(map)).map(OneOrMany::One)
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                seq: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                Vec::<Spanned<T>>::deserialize(de::value::SeqAccessDeserializer::new(seq))
                    .map(OneOrMany::Many)
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

/// An optional spanned number: the type of most keys.
pub(crate) type P = Option<Spanned<Number>>;

/// Returns the bytes of a file a model names (as written in the model), or why it cannot.
pub type Resolver<'a> = dyn Fn(&str) -> std::result::Result<Vec<u8>, String> + 'a;

pub(crate) fn invalid(key: &str, v: &Spanned<Number>, expected: &str) -> Error {
    Error::InvalidParameter {
        key: key.to_string(),
        value: v.get_ref().0,
        expected: expected.to_string(),
        span: Some(v.span()),
    }
}

/// What a parameter may be.
#[derive(Clone, Copy)]
pub(crate) enum Range_ {
    /// finite, > 0
    Positive,
    /// finite, >= 0
    NonNegative,
    /// > 0 or inf
    PositiveOrInf,
}

/// The documented physical range of a parameter, by its SI unit. Values outside it are
/// rejected before any numerics see them (a 1e300 kg pendulum or a 1e-308 kg one is a typing
/// error, and the arithmetic of M, C, K would overflow or underflow on it). `0` stays allowed
/// where a parameter may be absent, and `"inf"` where a stiffness may be rigid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicalRange {
    /// The unit, as written in messages.
    pub unit: &'static str,
    /// Smallest nonzero value.
    pub min: f64,
    /// Largest finite value.
    pub max: f64,
}

impl PhysicalRange {
    /// Every range, by unit (the README's table).
    pub const ALL: [PhysicalRange; 9] = [
        PhysicalRange {
            unit: "kg",
            min: 1e-9,
            max: 1e9,
        },
        PhysicalRange {
            unit: "kg m²",
            min: 1e-12,
            max: 1e9,
        },
        PhysicalRange {
            unit: "N/m",
            min: 1e-6,
            max: 1e15,
        },
        PhysicalRange {
            unit: "N m/rad",
            min: 1e-6,
            max: 1e15,
        },
        PhysicalRange {
            unit: "N s/m",
            min: 1e-9,
            max: 1e12,
        },
        PhysicalRange {
            unit: "N m s/rad",
            min: 1e-9,
            max: 1e12,
        },
        PhysicalRange {
            unit: "m",
            min: 1e-6,
            max: 1e3,
        },
        PhysicalRange {
            unit: "m²",
            min: 1e-12,
            max: 1e2,
        },
        PhysicalRange {
            unit: "Hz",
            min: 1e-6,
            max: 1e6,
        },
    ];

    /// The range of a quantity described as `"… (unit)"`.
    pub fn of(what: &str) -> Option<PhysicalRange> {
        let unit = what.rsplit_once('(')?.1.strip_suffix(')')?;
        Self::ALL.iter().copied().find(|r| r.unit == unit)
    }

    /// Checks a nonzero finite value.
    pub fn check(&self, key: &str, x: f64, what: &str, span: Option<Range<usize>>) -> Result<()> {
        if (self.min..=self.max).contains(&x.abs()) {
            return Ok(());
        }
        Err(Error::InvalidParameter {
            key: key.to_string(),
            value: x,
            expected: format!(
                "{what} must lie between {:e} and {:e} {} (the physical range aris accepts{})",
                self.min,
                self.max,
                self.unit,
                match self.unit {
                    "N/m" | "N m/rad" => "; 0 for none and \"inf\" for rigid where the key allows",
                    _ => "",
                }
            ),
            span,
        })
    }
}

pub(crate) struct Table<'a> {
    pub(crate) name: &'a str,
    pub(crate) span: Range<usize>,
}

impl Table<'_> {
    pub(crate) fn get(
        &self,
        key: &str,
        p: &P,
        range: Range_,
        default: Option<f64>,
        what: &str,
    ) -> Result<f64> {
        // The key's full name is only formatted for an error (studies validate every design).
        let full = || format!("{}.{}", self.name, key);
        let Some(v) = p else {
            return default.ok_or_else(|| Error::MissingParameter {
                key: full(),
                expected: what.to_string(),
                span: Some(self.span.clone()),
            });
        };
        let x = v.get_ref().0;
        let ok = match range {
            Range_::Positive => x.is_finite() && x > 0.0,
            Range_::NonNegative => x.is_finite() && x >= 0.0,
            Range_::PositiveOrInf => !x.is_nan() && x > 0.0,
        };
        if ok && x.is_finite() && x != 0.0 {
            if let Some(pr) = PhysicalRange::of(what) {
                if !(pr.min..=pr.max).contains(&x.abs()) {
                    pr.check(&full(), x, what, Some(v.span()))?;
                }
            }
        }
        if !ok {
            let expected = match range {
                Range_::Positive => format!("{what} must be a finite number above 0"),
                Range_::NonNegative => format!("{what} must be a finite number >= 0"),
                Range_::PositiveOrInf => format!("{what} must be above 0, or \"inf\" for rigid"),
            };
            return Err(invalid(&full(), v, &expected));
        }
        Ok(x)
    }
}
