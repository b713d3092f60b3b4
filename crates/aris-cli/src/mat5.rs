//! A writer for the small subset of the MATLAB Level 5 MAT-file format that `aris export`
//! needs: real double matrices, char row vectors and cell columns of char row vectors, each a
//! top-level variable, uncompressed, little-endian.
//!
//! Written by hand because no well-kept crate writes the format: `matfile` only reads it,
//! `matio-rs` binds the C library libmatio (not on the machines this builds on), and `matrw`
//! (0.1.x, one maintainer, its README warns that the API is not stable yet) would bring a
//! binary-parsing framework and a date library for what is some 150 lines here.
//!
//! The layout follows MathWorks, *MAT-File Format* (the Level 5 chapter: "MAT-File Header
//! Format", "Data Element Format", "miMATRIX Format" and its tables of data types and array
//! classes):
//!
//! - a 128-byte header: 116 bytes of descriptive text (padded with spaces), 8 bytes of
//!   subsystem-data offset (zero: none), the version `0x0100` and the endian indicator `IM`
//!   (the characters `M`, `I` written as the 16-bit value `0x4D49`, so a little-endian reader
//!   sees "IM");
//! - then one data element per variable: an 8-byte tag (`u32` data type, `u32` byte count)
//!   and its data, padded with zeros to a multiple of 8 bytes;
//! - a variable is an element of type `miMATRIX` (14) whose data are sub-elements: array flags
//!   (`miUINT32`, 8 bytes: the class in the low byte, no flag bits, then 0), dimensions
//!   (`miINT32`), the name (`miINT8`; empty for a cell's elements), then for `mxDOUBLE_CLASS`
//!   (6) the real part as `miDOUBLE` (9) in column-major order, for `mxCHAR_CLASS` (4) the
//!   characters as `miUTF16` (17) code units, and for `mxCELL_CLASS` (1) one `miMATRIX`
//!   element per cell, in column-major order.
//!
//! The test `export_state_space_to_python` reads what this writes with `scipy.io.loadmat`.

use nalgebra::DMatrix;

const MI_INT8: u32 = 1;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MI_UTF16: u32 = 17;

const MX_CELL: u32 = 1;
const MX_CHAR: u32 = 4;
const MX_DOUBLE: u32 = 6;

/// One variable's value.
pub enum Value<'a> {
    /// A real double matrix.
    Matrix(&'a DMatrix<f64>),
    /// A char row vector.
    Text(&'a str),
    /// A cell column (n × 1) of char row vectors.
    Texts(&'a [String]),
}

/// The bytes of a MAT-file holding `vars` (name, value) in order. Names must be valid MATLAB
/// identifiers (the caller's fixed names are).
///
/// Returns `None` if an element would exceed the format's 32-bit byte counts (4 GiB).
pub fn file(description: &str, vars: &[(&str, Value<'_>)]) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(4096);
    let mut text: Vec<u8> = description
        .bytes()
        .filter(|b| b.is_ascii())
        .take(116)
        .collect();
    text.resize(116, b' ');
    out.extend_from_slice(&text);
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(&u16::from_le_bytes(*b"IM").to_le_bytes());
    for (name, value) in vars {
        matrix_element(&mut out, name, value)?;
    }
    Some(out)
}

/// Appends a data element (tag, data, padding to 8 bytes).
fn element(out: &mut Vec<u8>, ty: u32, data: &[u8]) -> Option<()> {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&u32::try_from(data.len()).ok()?.to_le_bytes());
    out.extend_from_slice(data);
    pad(out);
    Some(())
}

fn pad(out: &mut Vec<u8>) {
    while out.len() % 8 != 0 {
        out.push(0);
    }
}

/// Appends one `miMATRIX` element: flags, dimensions, name, then the class's data.
fn matrix_element(out: &mut Vec<u8>, name: &str, value: &Value<'_>) -> Option<()> {
    let start = out.len();
    out.extend_from_slice(&MI_MATRIX.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes()); // byte count, filled in below
    let (class, rows, cols) = match value {
        Value::Matrix(m) => (MX_DOUBLE, m.nrows(), m.ncols()),
        Value::Text(s) => (MX_CHAR, 1, s.encode_utf16().count()),
        Value::Texts(v) => (MX_CELL, v.len(), 1),
    };
    let mut flags = Vec::with_capacity(8);
    flags.extend_from_slice(&class.to_le_bytes());
    flags.extend_from_slice(&0u32.to_le_bytes());
    element(out, MI_UINT32, &flags)?;
    let mut dims = Vec::with_capacity(8);
    for d in [rows, cols] {
        dims.extend_from_slice(&i32::try_from(d).ok()?.to_le_bytes());
    }
    element(out, MI_INT32, &dims)?;
    element(out, MI_INT8, name.as_bytes())?;
    match value {
        Value::Matrix(m) => {
            // nalgebra stores column-major, as the format does.
            let mut data = Vec::with_capacity(8 * m.len());
            for x in m.iter() {
                data.extend_from_slice(&x.to_le_bytes());
            }
            element(out, MI_DOUBLE, &data)?;
        }
        Value::Text(s) => {
            let data: Vec<u8> = s.encode_utf16().flat_map(|u| u.to_le_bytes()).collect();
            element(out, MI_UTF16, &data)?;
        }
        Value::Texts(v) => {
            for s in v.iter() {
                matrix_element(out, "", &Value::Text(s))?;
            }
        }
    }
    let len = u32::try_from(out.len() - start - 8).ok()?;
    out[start + 4..start + 8].copy_from_slice(&len.to_le_bytes());
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header and a 1×1 double laid out byte by byte as the format document describes a
    /// miMATRIX element (flags, dims, name "x", one miDOUBLE).
    #[test]
    fn layout_of_a_scalar() {
        let m = DMatrix::from_element(1, 1, 2.5);
        let b = file("MATLAB 5.0 MAT-file", &[("x", Value::Matrix(&m))]).unwrap();
        assert_eq!(&b[..19], b"MATLAB 5.0 MAT-file");
        assert_eq!(b[115], b' ');
        assert_eq!(&b[124..128], &[0x00, 0x01, b'I', b'M']);
        let e = &b[128..];
        let u = |k: usize| u32::from_le_bytes(e[4 * k..4 * k + 4].try_into().unwrap());
        // Tag: miMATRIX; then flags (8 + 8), dims (8 + 8), name (8 + 1 padded to 8), the
        // double (8 + 8): 64 bytes after the tag.
        assert_eq!(u(0), MI_MATRIX);
        assert_eq!(u(1) as usize, e.len() - 8);
        assert_eq!((u(2), u(3), u(4), u(5)), (MI_UINT32, 8, MX_DOUBLE, 0));
        assert_eq!((u(6), u(7), u(8), u(9)), (MI_INT32, 8, 1, 1));
        assert_eq!((u(10), u(11)), (MI_INT8, 1));
        assert_eq!(e[48], b'x');
        assert_eq!((u(14), u(15)), (MI_DOUBLE, 8));
        assert_eq!(f64::from_le_bytes(e[64..72].try_into().unwrap()), 2.5);
        assert_eq!(e.len(), 72);
        assert_eq!(b.len() % 8, 0);
    }
}
