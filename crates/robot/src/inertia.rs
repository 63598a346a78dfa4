//! Inertial and drive parameters of a link and its joint (section 1.5).

use nalgebra::{Matrix3, Vector3};

/// The ten standard inertial parameters of link j in Khalil's form [1.89], about the frame origin
/// O_j and in the axes of R_j: `K_j = [XX XY XZ YY YZ ZZ MX MY MZ M]`.
///
/// `XY = -∫xy dm` etc. already carry the minus sign, so [`LinkInertia::inertia_tensor`] is the
/// true tensor; `MS = (MX, MY, MZ) = M * S_j` is the first moment of mass (S_j = O_j G_j).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkInertia {
    /// ∫(y² + z²) dm.
    pub xx: f64,
    /// -∫xy dm.
    pub xy: f64,
    /// -∫xz dm.
    pub xz: f64,
    /// ∫(x² + z²) dm.
    pub yy: f64,
    /// -∫yz dm.
    pub yz: f64,
    /// ∫(x² + y²) dm.
    pub zz: f64,
    /// First moment of mass, x component.
    pub mx: f64,
    /// First moment of mass, y component.
    pub my: f64,
    /// First moment of mass, z component.
    pub mz: f64,
    /// Mass.
    pub m: f64,
}

impl LinkInertia {
    /// The parameter names in the order of [`LinkInertia::to_array`].
    pub const NAMES: [&'static str; 10] =
        ["XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX", "MY", "MZ", "M"];

    /// From the mass, the centre of mass `com` (in R_j) and the inertia tensor `inertia_com` about
    /// the centre of mass in axes parallel to R_j, by the parallel-axis theorem [1.99]:
    /// `J = I_G - M hat(S) hat(S)`.
    pub fn from_mass_com(mass: f64, com: Vector3<f64>, inertia_com: Matrix3<f64>) -> Self {
        let s = kinesight_spatial::skew(&com);
        let j = inertia_com - s * s * mass;
        let ms = com * mass;
        Self::from_tensor(mass, ms, &j)
    }

    /// From the mass, the first moment `ms` and the tensor `j` about O_j.
    pub fn from_tensor(mass: f64, ms: Vector3<f64>, j: &Matrix3<f64>) -> Self {
        Self {
            xx: j[(0, 0)],
            xy: j[(0, 1)],
            xz: j[(0, 2)],
            yy: j[(1, 1)],
            yz: j[(1, 2)],
            zz: j[(2, 2)],
            mx: ms.x,
            my: ms.y,
            mz: ms.z,
            m: mass,
        }
    }

    /// The inertia tensor about O_j, `jJj` [1.89].
    #[inline]
    pub fn inertia_tensor(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.xx, self.xy, self.xz, self.xy, self.yy, self.yz, self.xz, self.yz, self.zz,
        )
    }

    /// The first moment of mass `MS_j`.
    #[inline]
    pub fn first_moment(&self) -> Vector3<f64> {
        Vector3::new(self.mx, self.my, self.mz)
    }

    /// The parameters as `[XX XY XZ YY YZ ZZ MX MY MZ M]`.
    pub fn to_array(&self) -> [f64; 10] {
        [self.xx, self.xy, self.xz, self.yy, self.yz, self.zz, self.mx, self.my, self.mz, self.m]
    }

    /// The inverse of [`LinkInertia::to_array`].
    pub fn from_array(k: &[f64; 10]) -> Self {
        Self {
            xx: k[0],
            xy: k[1],
            xz: k[2],
            yy: k[3],
            yz: k[4],
            zz: k[5],
            mx: k[6],
            my: k[7],
            mz: k[8],
            m: k[9],
        }
    }

    /// The same body expressed in another frame: `self` is given in frame b (about O_b), the
    /// result in frame a (about O_a), with `a_from_b` = (rotation R, origin of b in a: p)
    /// (the lambda matrix of [1.140], in closed form):
    /// `J_a = R J R^T + M (p^T p I - p p^T) + 2 (p . R MS) I - p (R MS)^T - (R MS) p^T`,
    /// `MS_a = R MS + M p`.
    pub fn transformed(&self, rotation: &Matrix3<f64>, p: &Vector3<f64>) -> Self {
        let c = rotation * self.first_moment();
        // R J R^T, of which only the six distinct entries of the symmetric result are formed.
        let a = rotation * self.inertia_tensor();
        let r = rotation;
        let rjr = |i: usize, j: usize| {
            a[(i, 0)] * r[(j, 0)] + a[(i, 1)] * r[(j, 1)] + a[(i, 2)] * r[(j, 2)]
        };
        // Parallel-axis terms: M (p.p) + 2 p.c on the diagonal, minus p_i q_j + c_i p_j with
        // q = M p + c (symmetric in i, j).
        let diagonal = self.m * p.dot(p) + 2.0 * p.dot(&c);
        let q = p * self.m + c;
        let shift = |i: usize, j: usize| p[i] * q[j] + c[i] * p[j];
        Self {
            xx: rjr(0, 0) + diagonal - shift(0, 0),
            xy: rjr(0, 1) - shift(0, 1),
            xz: rjr(0, 2) - shift(0, 2),
            yy: rjr(1, 1) + diagonal - shift(1, 1),
            yz: rjr(1, 2) - shift(1, 2),
            zz: rjr(2, 2) + diagonal - shift(2, 2),
            mx: q.x,
            my: q.y,
            mz: q.z,
            m: self.m,
        }
    }

    /// The sum of two bodies expressed in the same frame.
    pub fn add(&self, other: &Self) -> Self {
        let (a, b) = (self.to_array(), other.to_array());
        Self::from_array(&std::array::from_fn(|i| a[i] + b[i]))
    }
}

/// Joint-side drive and friction parameters of joint j (sections 1.5.1.4-1.5.1.5).
///
/// Friction torque [1.108] (with the Coulomb level allowed to differ by direction, as Peter
/// Corke's toolbox models it): `coulomb_positive` for qdot > 0, `coulomb_negative` for qdot < 0
/// (a negative number), 0 at rest, plus `viscous * qdot`; `offset` is a constant torque offset.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointDrive {
    /// Rotor and transmission inertia on the joint side, `Ia = N^2 Jm` [1.110].
    pub ia: f64,
    /// Coulomb friction torque while qdot > 0 (Fs).
    pub coulomb_positive: f64,
    /// Coulomb friction torque while qdot < 0 (-Fs for symmetric friction).
    pub coulomb_negative: f64,
    /// Viscous friction coefficient Fv.
    pub viscous: f64,
    /// Constant torque offset.
    pub offset: f64,
    /// Gear ratio N (motor velocity / joint velocity), used to convert motor currents and
    /// motor-side parameters; 1 when the description gives joint-side values only.
    pub gear_ratio: f64,
}

impl JointDrive {
    /// Symmetric Coulomb (Fs) and viscous (Fv) friction with rotor inertia Ia (Khalil's form).
    pub fn khalil(ia: f64, fs: f64, fv: f64) -> Self {
        Self {
            ia,
            coulomb_positive: fs,
            coulomb_negative: -fs,
            viscous: fv,
            offset: 0.0,
            gear_ratio: 1.0,
        }
    }

    /// From motor-side values (Peter Corke's `Jm`, `B`, `Tc`, `G`): `Ia = G^2 Jm`, `Fv = G^2 B`,
    /// Coulomb `|G| Tc`.
    pub fn from_motor(
        gear_ratio: f64,
        motor_inertia: f64,
        motor_viscous: f64,
        motor_coulomb: [f64; 2],
    ) -> Self {
        let g2 = gear_ratio * gear_ratio;
        Self {
            ia: g2 * motor_inertia,
            coulomb_positive: gear_ratio.abs() * motor_coulomb[0],
            coulomb_negative: gear_ratio.abs() * motor_coulomb[1],
            viscous: g2 * motor_viscous,
            offset: 0.0,
            gear_ratio,
        }
    }

    /// The friction torque at joint velocity `qd` [1.108] plus the offset.
    #[inline]
    pub fn friction(&self, qd: f64) -> f64 {
        let coulomb = if qd > 0.0 {
            self.coulomb_positive
        } else if qd < 0.0 {
            self.coulomb_negative
        } else {
            0.0
        };
        coulomb + self.viscous * qd + self.offset
    }
}
