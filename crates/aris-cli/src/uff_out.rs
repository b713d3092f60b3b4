//! `--uff OUT.uff`: the computed frequency responses as UFF 58 datasets (`aris frf`) and the
//! damped modes as UFF 55 datasets (`aris modes`), each file opened by a 151 header and 164
//! (SI) units, written atomically.
//!
//! Names → DOFs (README, "UFF"): the last part of a name (after the last `.` or `_`) gives the
//! direction — `x`, `y`, `z`, `ux`…`uz`, `fx`…`fz`, `ax`…`az`, `vx`…, `dx`… are translations
//! ±1..3, `rx`…`rz`, `mx`…`mz` rotations 4..6 — and anything else is a scalar (direction 0).
//! In 58 sets the response node is the output's 1-based index among the model's outputs and
//! the reference node the input's among its inputs; ID line 1 holds `output / input` in full.
//! In 55 sets a coordinate with a direction is that DOF of the node named by the rest of its
//! name (`gearbox.rx` → node `gearbox`, RX); any other coordinate (`z_r`, `phi_d`, `q1`) is a
//! node of its own with its value as the Z translation (aris's isolators act along their axis,
//! the rig's along Z); nodes are numbered 1, 2, … in the order of the coordinates.

use std::path::Path;

use anyhow::Result;
use aris::config::Model;
use aris::frf::{FrequencyResponse, C64};
use aris::uff::{
    self, Abscissa, Analysis55, Axis, Dataset, Dof, NodeValues, Ordinate, Precision, Uff151,
    Uff164, Uff55, Uff58,
};

/// Text as the format's ASCII fields take it: common symbols spelled out, cut to `width`.
fn ascii(s: &str, width: usize) -> String {
    let mut out = String::new();
    for c in s.chars() {
        match c {
            '²' => out.push_str("^2"),
            '³' => out.push_str("^3"),
            'µ' | 'μ' => out.push('u'),
            '·' | '×' => out.push('*'),
            'Δ' => out.push('d'),
            'φ' => out.push_str("phi"),
            'ω' => out.push('w'),
            'ζ' => out.push_str("zeta"),
            c if (' '..='~').contains(&c) => out.push(c),
            _ => out.push('?'),
        }
    }
    if out.len() > width {
        out.truncate(width);
    }
    out
}

/// The UFF direction of a name's last part (see the module documentation).
pub fn direction(name: &str) -> i32 {
    let last = name.rsplit(['.', '_']).next().unwrap_or(name);
    let axis = |c: u8| match c {
        b'x' => Some(0),
        b'y' => Some(1),
        b'z' => Some(2),
        _ => None,
    };
    match last.as_bytes() {
        [c] => axis(*c).map_or(0, |a| a + 1),
        [k, c] => match (k, axis(*c)) {
            (b'u' | b'f' | b'a' | b'v' | b'd', Some(a)) => a + 1,
            (b'r' | b'm', Some(a)) => a + 4,
            _ => 0,
        },
        _ => 0,
    }
}

/// Specific data type of a unit's numerator (records 9 and 10 of dataset 58).
fn data_type(unit: &str) -> i32 {
    let num = unit.split('/').next().unwrap_or("").trim();
    let per_s2 = unit.contains("s²") || unit.contains("s^2");
    match num {
        "m" | "mm" if per_s2 => 12,
        "m" | "mm" if unit.contains("m/s") => 11,
        "m" | "mm" | "rad" => 8,
        "N" | "N m" => 9,
        "Pa" | "bar" => 15,
        "1" => 1,
        _ => 0,
    }
}

fn header(file: &Path, what: &str) -> Vec<Dataset> {
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    vec![
        Dataset::Header(Uff151 {
            model_name: ascii(&name, 80),
            description: what.into(),
            db_app: "aris".into(),
            program: format!("aris {}", env!("CARGO_PKG_VERSION")),
            ..Uff151::default()
        }),
        Dataset::Units(Uff164::si()),
    ]
}

fn save(path: &Path, sets: &[Dataset]) -> Result<()> {
    let bytes = uff::write(sets)?;
    crate::write::atomic(path, &bytes)
}

/// Checks `path` may be written and differs from the run's other outputs.
pub fn check_path(path: &Path, others: &[Option<&Path>]) -> Result<()> {
    crate::write::resolve(path)?;
    for o in others.iter().flatten() {
        crate::write::distinct(o, path)?;
    }
    Ok(())
}

/// `aris frf … --uff PATH`: one double-precision ASCII 58 (FRF) per channel.
#[allow(clippy::too_many_arguments)]
pub fn frf(
    file: &Path,
    model: &Model,
    frf: &FrequencyResponse,
    input: usize,
    outs: &[usize],
    log: bool,
    path: &Path,
    json: bool,
) -> Result<()> {
    let lm = &model.linear;
    let freqs = &frf.frequencies_hz[..];
    let input_name = &lm.inputs()[input].name;
    let n = freqs.len();
    let abscissa = if log {
        Abscissa::Uneven(freqs.to_vec())
    } else {
        Abscissa::Even {
            start: freqs[0],
            step: (freqs[n - 1] - freqs[0]) / (n - 1) as f64,
        }
    };
    let mut sets = header(file, "aris frf: frequency response");
    for (c, &o) in frf.channels.iter().zip(outs) {
        let mut f = Uff58::new(abscissa.clone(), Ordinate::Complex(c.values.clone()));
        f.id[0] = ascii(&format!("{} / {}", c.output, input_name), 80);
        f.id[1] = ascii(&file.display().to_string(), 80);
        f.id[3] = "aris frf".into();
        f.function_type = uff::function_type::FRF;
        f.precision = Precision::Double;
        f.response = Dof {
            entity: ascii(&c.output, 10),
            node: o as i64 + 1,
            direction: direction(&c.output),
        };
        f.reference = Dof {
            entity: ascii(input_name, 10),
            node: input as i64 + 1,
            direction: direction(input_name),
        };
        f.abscissa_axis = Axis {
            data_type: 18,
            label: "Frequency".into(),
            units: "Hz".into(),
            ..Axis::default()
        };
        let den = c.unit.rsplit_once('/').map_or(c.unit.as_str(), |(_, b)| b);
        f.ordinate_axis = Axis {
            data_type: data_type(&c.unit),
            label: ascii(&c.output, 20),
            units: ascii(&c.unit, 20),
            ..Axis::default()
        };
        f.denominator_axis = Axis {
            data_type: 13,
            label: ascii(input_name, 20),
            units: ascii(den, 20),
            ..Axis::default()
        };
        sets.push(Dataset::Function(f));
    }
    save(path, &sets)?;
    if !json {
        crate::outln!(
            "wrote {} ({} UFF 58 set(s), response nodes = output numbers, reference node {} = `{input_name}`)",
            path.display(),
            frf.channels.len(),
            input + 1
        );
    }
    Ok(())
}

/// Nodes and directions of the coordinates: (node index 0-based, DOF 0..6), node names.
pub fn coordinate_dofs(coords: &[String]) -> (Vec<(usize, usize)>, Vec<String>) {
    let mut names: Vec<String> = Vec::new();
    let mut dofs = Vec::new();
    for c in coords {
        let d = direction(c);
        let (node, dof) = if d > 0 {
            let cut = c.rfind(['.', '_']).unwrap_or(0);
            (c[..cut].to_string(), d as usize - 1)
        } else {
            (c.clone(), 2)
        };
        let k = names.iter().position(|n| *n == node).unwrap_or_else(|| {
            names.push(node);
            names.len() - 1
        });
        dofs.push((k, dof));
    }
    (dofs, names)
}

/// `aris modes … --uff PATH`: one 55 (complex eigenvalue, first order) per damped mode.
pub fn modes(file: &Path, path: &Path, json: bool) -> Result<()> {
    check_path(path, &[])?;
    let model = crate::load::load(file)?;
    let m = aris::modes::modes(&model.linear)?;
    let (dofs, names) = coordinate_dofs(&m.coordinates);
    let ndv = if dofs.iter().any(|&(_, d)| d >= 3) {
        6
    } else {
        3
    };
    let map: Vec<String> = names
        .iter()
        .enumerate()
        .map(|(k, n)| format!("{}={n}", k + 1))
        .collect();
    let map = map.join(" ");
    let mut sets = header(file, "aris modes: damped modes");
    for (k, md) in m.modes.iter().enumerate() {
        let mut values = vec![C64::new(0.0, 0.0); names.len() * ndv];
        for (&(node, dof), v) in dofs.iter().zip(&md.shape) {
            values[node * ndv + dof] = *v;
        }
        let mut id: [String; 5] = std::array::from_fn(|_| "NONE".to_string());
        id[0] = ascii(
            &format!(
                "aris mode {}: f = {:.6} Hz, zeta = {:.6}",
                k + 1,
                md.frequency_hz,
                md.damping_ratio
            ),
            80,
        );
        id[1] = ascii(&file.display().to_string(), 80);
        id[3] = ascii(&format!("nodes: {map}"), 80);
        sets.push(Dataset::Modal(Uff55 {
            id,
            model_type: 1,
            analysis: Analysis55::ComplexMode {
                second_order: false,
                load_case: 0,
                mode: k as i64 + 1,
                eigenvalue: md.eigenvalue,
                modal_a: C64::new(0.0, 0.0),
                modal_b: C64::new(0.0, 0.0),
            },
            data_characteristic: if ndv == 6 { 3 } else { 2 },
            specific_data_type: 8,
            values_per_node: ndv,
            nodes: (1..=names.len() as i64).collect(),
            values: NodeValues::Complex(values),
        }));
    }
    save(path, &sets)?;
    if !json {
        crate::outln!(
            "wrote {} ({} UFF 55 set(s); nodes: {map})",
            path.display(),
            m.modes.len()
        );
    }
    Ok(())
}
