//! The uniaxial functional model (paper section 6, Fig. 9).
//!
//! The rotor-transmission mass M_R hangs on a very weak air spring; the fuselage mass M_F
//! hangs from it through the isolator; both are guided vertically by weak leaf springs; a
//! shaker drives M_R with the force F_R. All rig springs are optional (zero: the free-free
//! condition of the flying helicopter).
//!
//! Channels (per unit F_R, e^{iωt} convention):
//!
//! | channel | definition | unit |
//! |---|---|---|
//! | `transmissibility` | fuselage-c.g. transmissibility M_F z̈_F / F_R (Figs. 10, 11) | 1 |
//! | `acc_r`, `acc_f`, `acc_d` | z̈_R, z̈_F, z̈_D | m/s²/N |
//! | `dz` | relative displacement Δz = z_F − z_R | m/N |
//! | `delta_p` | hydraulic: fluid pressure Δp (see [`crate::isolator::Hydraulic`]) | Pa/N |
//! | `phi_d` | mechanical: bar angle φ_D | rad/N |

use crate::error::Result;
use crate::isolator::Isolator;
use crate::system::{Element, ElementKind, Input, LinearModel, Output, Quantity};

/// The test rig's masses and springs.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    /// Rotor-transmission mass M_R, kg.
    pub m_r: f64,
    /// Fuselage mass M_F, kg.
    pub m_f: f64,
    /// Air spring under M_R, N/m.
    pub k_air: f64,
    /// Air spring damping, N·s/m.
    pub c_air: f64,
    /// Leaf-spring guide of M_R, N/m.
    pub k_leaf_r: f64,
    /// Its damping, N·s/m.
    pub c_leaf_r: f64,
    /// Leaf-spring guide of M_F, N/m.
    pub k_leaf_f: f64,
    /// Its damping, N·s/m.
    pub c_leaf_f: f64,
}

/// Name of the rig's input: the shaker force on M_R.
pub const INPUT: &str = "f_r";

/// Name of the fuselage-c.g. transmissibility channel.
pub const TRANSMISSIBILITY: &str = "transmissibility";

impl Rig {
    /// A rig with no springs or dampers of its own: the free-free condition of the flying
    /// helicopter, M_R and M_F joined only by the isolator.
    pub fn free_free(m_r: f64, m_f: f64) -> Self {
        Self {
            m_r,
            m_f,
            k_air: 0.0,
            c_air: 0.0,
            k_leaf_r: 0.0,
            c_leaf_r: 0.0,
            k_leaf_f: 0.0,
            c_leaf_f: 0.0,
        }
    }

    /// The reference for isolation efficiency: the same rig with the isolator replaced by a
    /// rigid link (z_R = z_F, eliminated exactly) and without the isolator's own masses. For a
    /// free-free rig its transmissibility is M_F / (M_R + M_F) at every frequency.
    pub fn rigid_model(&self) -> Result<LinearModel> {
        let mut m = LinearModel::new();
        let zr = m.coordinate("z_r");
        let zf = m.coordinate("z_f");
        self.add_rig_elements(&mut m, zr, zf)?;
        m.add(Element::new(
            "rigid link",
            ElementKind::Rigid,
            vec![(zr, 1.0), (zf, -1.0)],
        ))?;
        m.add_input(Input {
            name: INPUT.into(),
            on: vec![(zr, 1.0)],
        })?;
        m.add_output(Output::of(
            TRANSMISSIBILITY,
            "1",
            Quantity::Acceleration,
            vec![(zf, self.m_f)],
        ))?;
        Ok(m)
    }

    fn add_rig_elements(&self, m: &mut LinearModel, zr: usize, zf: usize) -> Result<()> {
        let els = [
            ("rig.m_r", ElementKind::Inertia(self.m_r), zr),
            ("rig.m_f", ElementKind::Inertia(self.m_f), zf),
            ("rig.k_air", ElementKind::Spring(self.k_air), zr),
            ("rig.c_air", ElementKind::Damper(self.c_air), zr),
            ("rig.k_leaf_r", ElementKind::Spring(self.k_leaf_r), zr),
            ("rig.c_leaf_r", ElementKind::Damper(self.c_leaf_r), zr),
            ("rig.k_leaf_f", ElementKind::Spring(self.k_leaf_f), zf),
            ("rig.c_leaf_f", ElementKind::Damper(self.c_leaf_f), zf),
        ];
        for (name, kind, at) in els {
            m.add(Element::new(name, kind, vec![(at, 1.0)]))?;
        }
        Ok(())
    }

    /// The rig with `isolator` between M_R and M_F, as a linear model with the channels above.
    pub fn model(&self, isolator: &Isolator) -> Result<LinearModel> {
        let mut m = LinearModel::new();
        let zr = m.coordinate("z_r");
        let zf = m.coordinate("z_f");
        self.add_rig_elements(&mut m, zr, zf)?;
        m.add_input(Input {
            name: INPUT.into(),
            on: vec![(zr, 1.0)],
        })?;
        let acc = Quantity::Acceleration;
        m.add_output(Output::of(TRANSMISSIBILITY, "1", acc, vec![(zf, self.m_f)]))?;
        let zd = match isolator {
            Isolator::Mechanical(mech) => mech.add_to(&mut m, "", zr, zf)?.0,
            Isolator::Hydraulic(h) => h.add_to(&mut m, "", zr, zf)?,
        };
        m.add_output(Output::of("acc_r", "m/s²/N", acc, vec![(zr, 1.0)]))?;
        m.add_output(Output::of("acc_f", "m/s²/N", acc, vec![(zf, 1.0)]))?;
        m.add_output(Output::of("acc_d", "m/s²/N", acc, vec![(zd, 1.0)]))?;
        m.add_output(Output::of(
            "dz",
            "m/N",
            Quantity::Displacement,
            vec![(zf, 1.0), (zr, -1.0)],
        ))?;
        match isolator {
            Isolator::Mechanical(_) => {
                let ph = m.index_of("phi_d").expect("added by the isolator");
                m.add_output(Output::of(
                    "phi_d",
                    "rad/N",
                    Quantity::Displacement,
                    vec![(ph, 1.0)],
                ))?;
            }
            Isolator::Hydraulic(h) => {
                // Δp = −(M_D z̈_D + k_z (z_D − z_R) + c_z (ż_D − ż_R)) / A_s
                let s = -1.0 / h.a_s;
                m.add_output(Output {
                    name: "delta_p".into(),
                    unit: "Pa/N".into(),
                    displacement: vec![(zd, s * h.k_z), (zr, -s * h.k_z)],
                    velocity: vec![(zd, s * h.c_z), (zr, -s * h.c_z)],
                    acceleration: vec![(zd, s * h.m_d)],
                })?;
            }
        }
        Ok(m)
    }
}
