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
use crate::system::LinearModel;
use crate::tangent::{ElementSink, Part, Scalar};

/// The test rig's masses and springs.
#[derive(Debug, Clone, PartialEq)]
pub struct Rig<T = f64> {
    /// Rotor-transmission mass M_R, kg.
    pub m_r: T,
    /// Fuselage mass M_F, kg.
    pub m_f: T,
    /// Air spring under M_R, N/m.
    pub k_air: T,
    /// Air spring damping, N·s/m.
    pub c_air: T,
    /// Leaf-spring guide of M_R, N/m.
    pub k_leaf_r: T,
    /// Its damping, N·s/m.
    pub c_leaf_r: T,
    /// Leaf-spring guide of M_F, N/m.
    pub k_leaf_f: T,
    /// Its damping, N·s/m.
    pub c_leaf_f: T,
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

    /// The keys of its values, as the file names them.
    pub const KEYS: &'static [&'static str] = &[
        "m_r", "m_f", "k_air", "c_air", "k_leaf_r", "c_leaf_r", "k_leaf_f", "c_leaf_f",
    ];

    /// The same rig with each value `v` of key `k` replaced by `f(k, v)`.
    pub fn map<U>(&self, f: impl Fn(&'static str, f64) -> U) -> Rig<U> {
        Rig {
            m_r: f("m_r", self.m_r),
            m_f: f("m_f", self.m_f),
            k_air: f("k_air", self.k_air),
            c_air: f("c_air", self.c_air),
            k_leaf_r: f("k_leaf_r", self.k_leaf_r),
            c_leaf_r: f("c_leaf_r", self.c_leaf_r),
            k_leaf_f: f("k_leaf_f", self.k_leaf_f),
            c_leaf_f: f("c_leaf_f", self.c_leaf_f),
        }
    }

    /// The reference for isolation efficiency: the same rig with the isolator replaced by a
    /// rigid link (z_R = z_F, eliminated exactly) and without the isolator's own masses. For a
    /// free-free rig its transmissibility is M_F / (M_R + M_F) at every frequency.
    pub fn rigid_model(&self) -> Result<LinearModel> {
        let mut m = LinearModel::new();
        self.build_rigid(&mut m)?;
        Ok(m)
    }

    /// The rig with `isolator` between M_R and M_F, as a linear model with the channels above.
    pub fn model(&self, isolator: &Isolator) -> Result<LinearModel> {
        let mut m = LinearModel::new();
        self.build(&mut m, isolator)?;
        Ok(m)
    }
}

impl<T: Scalar> Rig<T> {
    /// [`Rig::rigid_model`] into any element sink.
    pub fn build_rigid<S: ElementSink<T>>(&self, m: &mut S) -> Result<()> {
        let one = T::one();
        let zr = m.coordinate("z_r");
        let zf = m.coordinate("z_f");
        self.add_rig_elements(m, zr, zf)?;
        m.element(
            "rigid link".into(),
            Part::Rigid,
            vec![(zr, one), (zf, -one)],
        )?;
        m.input(INPUT, vec![(zr, one)])?;
        m.output(TRANSMISSIBILITY, "1", vec![], vec![], vec![(zf, self.m_f)])
    }

    fn add_rig_elements<S: ElementSink<T>>(&self, m: &mut S, zr: usize, zf: usize) -> Result<()> {
        let els = [
            ("rig.m_r", Part::Inertia(self.m_r), zr),
            ("rig.m_f", Part::Inertia(self.m_f), zf),
            ("rig.k_air", Part::Spring(self.k_air), zr),
            ("rig.c_air", Part::Damper(self.c_air), zr),
            ("rig.k_leaf_r", Part::Spring(self.k_leaf_r), zr),
            ("rig.c_leaf_r", Part::Damper(self.c_leaf_r), zr),
            ("rig.k_leaf_f", Part::Spring(self.k_leaf_f), zf),
            ("rig.c_leaf_f", Part::Damper(self.c_leaf_f), zf),
        ];
        let names = m.keeps_names();
        for (name, kind, at) in els {
            let name = if names { name.into() } else { String::new() };
            m.element(name, kind, vec![(at, T::one())])?;
        }
        Ok(())
    }

    /// [`Rig::model`] into any element sink.
    pub fn build<S: ElementSink<T>>(&self, m: &mut S, isolator: &Isolator<T>) -> Result<()> {
        let one = T::one();
        let zr = m.coordinate("z_r");
        let zf = m.coordinate("z_f");
        self.add_rig_elements(m, zr, zf)?;
        m.input(INPUT, vec![(zr, one)])?;
        m.output(TRANSMISSIBILITY, "1", vec![], vec![], vec![(zf, self.m_f)])?;
        let (zd, ph) = match isolator {
            Isolator::Mechanical(mech) => {
                let (zd, ph) = mech.build(m, "", zr, zf)?;
                (zd, Some(ph))
            }
            Isolator::Hydraulic(h) => (h.build(m, "", zr, zf)?, None),
        };
        let acc = |c: Vec<(usize, T)>| (vec![], vec![], c);
        for (name, at) in [("acc_r", zr), ("acc_f", zf), ("acc_d", zd)] {
            let (d, v, a) = acc(vec![(at, one)]);
            m.output(name, "m/s²/N", d, v, a)?;
        }
        m.output("dz", "m/N", vec![(zf, one), (zr, -one)], vec![], vec![])?;
        match isolator {
            Isolator::Mechanical(_) => {
                let ph = ph.expect("added by the isolator");
                m.output("phi_d", "rad/N", vec![(ph, one)], vec![], vec![])?;
            }
            Isolator::Hydraulic(h) => {
                // Δp = −(M_D z̈_D + k_z (z_D − z_R) + c_z (ż_D − ż_R)) / A_s
                let s = -h.a_s.recip();
                m.output(
                    "delta_p",
                    "Pa/N",
                    vec![(zd, s * h.k_z), (zr, -s * h.k_z)],
                    vec![(zd, s * h.c_z), (zr, -s * h.c_z)],
                    vec![(zd, s * h.m_d)],
                )?;
            }
        }
        Ok(())
    }
}
