//! Robot description files (`calib/robots/*.toml`).
//!
//! ```toml
//! name = "Staubli RX-90"
//! convention = "khalil"          # Khalil-Kleinfinger (default), or "dh" for standard DH
//!
//! [base]                         # Z, optional: translation + rpy | theta_u | khalil
//! translation = [0.0, 0.0, 0.0]
//! rpy = [0.0, 0.0, 0.0]          # fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll)
//!
//! [tool]                         # E, optional, same forms
//! translation = [0.0, 0.0, 0.1]
//!
//! [[joints]]                     # one table per joint, base to tip
//! name = "shoulder"
//! sigma = 0                      # 0 revolute, 1 prismatic, 2 fixed (or type = "revolute")
//! alpha = "pi/2"                 # khalil: [beta,] alpha, d, theta, r; dh: d, a, alpha, theta
//! d = 0.0
//! theta = 0.0
//! r = 0.0
//! limits = ["-160deg", "160deg"] # optional
//!
//! [joints.inertia]               # optional, link j: Khalil's standard parameters about O_j in R_j
//! xx = 0.1                       #   xx xy xz yy yz zz mx my mz m (xy = -∫xy dm, etc.)
//! # or: mass = 2.0, com = [x, y, z], inertia_com = [xx, yy, zz, xy, yz, xz] (tensor entries about
//! # the centre of mass), in the description's link frame (the DH frame for convention = "dh")
//!
//! [joints.drive]                 # optional, joint j: joint-side values ...
//! ia = 0.5                       #   rotor inertia; fs = Coulomb (or [at qd > 0, at qd < 0]);
//! fv = 0.1                       #   fv = viscous; offset = torque offset; gear_ratio = N
//! # ... or motor-side ones (Peter Corke's Jm, B, Tc): motor_inertia, motor_viscous,
//! # motor_coulomb = [Tc+, Tc-] with gear_ratio: Ia = N^2 Jm, Fv = N^2 B, Coulomb |N| Tc
//!
//! [encoder]                      # optional: q = Kc qc + q0
//! kc = [[...], ...]              # n x n, or `gains = [...]` for a diagonal Kc
//! q0 = [...]
//!
//! gravity = [0.0, 0.0, -9.81]    # optional, in the world frame (top level, before any table)
//! ```
//!
//! Angles (and every other number) may be written as numbers (radians, metres) or as strings:
//! `"pi/2"`, `"-3*pi/4"`, `"90deg"`. Unknown fields are errors, so a typo never passes silently.

use std::path::Path;

use kinesight_spatial::Pose;
use nalgebra::{DMatrix, DVector, Rotation3, Translation3, Vector3};
use serde::Deserialize;

use crate::{
    DhParameters, EncoderMap, Joint, JointDrive, JointType, LinkInertia, MdhParameters, Robot,
    RobotError,
};

/// The robots shipped in `calib/robots/`, by name: (name, TOML text).
pub const SHIPPED: &[(&str, &str)] = &[
    ("rx90", include_str!("../../../calib/robots/rx90.toml")),
    ("puma560", include_str!("../../../calib/robots/puma560.toml")),
    ("panda", include_str!("../../../calib/robots/panda.toml")),
    ("planar2r", include_str!("../../../calib/robots/planar2r.toml")),
    ("planar3r", include_str!("../../../calib/robots/planar3r.toml")),
];

/// Loads a robot given by a path (`.toml` description or `.urdf`) or by the name of a shipped
/// robot (`rx90`, `puma560`, `panda`, `planar2r`, `planar3r`).
pub fn load(name_or_path: &str) -> Result<Robot, RobotError> {
    let path = Path::new(name_or_path);
    if path.is_file() {
        return load_file(path);
    }
    let key = name_or_path.trim().to_ascii_lowercase().replace(['-', '_', ' '], "");
    if let Some((name, text)) = SHIPPED.iter().find(|(n, _)| *n == key) {
        return from_toml_str(text, Path::new(&format!("calib/robots/{name}.toml")));
    }
    Err(RobotError::UnknownRobot {
        name: name_or_path.to_string(),
        shipped: SHIPPED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
    })
}

/// Loads a robot file: URDF if its extension is `.urdf`, TOML otherwise.
pub fn load_file(path: &Path) -> Result<Robot, RobotError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| RobotError::Io { path: path.to_path_buf(), source })?;
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("urdf")) {
        crate::urdf::from_urdf_str(&text, None, path)
    } else {
        from_toml_str(&text, path)
    }
}

/// Parses a TOML robot description; `path` is only used in error messages.
pub fn from_toml_str(text: &str, path: &Path) -> Result<Robot, RobotError> {
    let file: RobotFile = parse(text, path)?;
    build(file, path)
}

fn parse(text: &str, path: &Path) -> Result<RobotFile, RobotError> {
    let deserializer = toml::Deserializer::parse(text)
        .map_err(|e| RobotError::Parse { path: path.to_path_buf(), message: e.to_string() })?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let field = e.path().to_string();
        let message = e.into_inner().to_string();
        RobotError::Parse {
            path: path.to_path_buf(),
            message: if field == "." { message } else { format!("field `{field}`: {message}") },
        }
    })
}

/// A number in a robot file: a TOML float or integer, or a string such as `"pi/2"` or `"90deg"`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Number(pub f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Number;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number, or a string such as \"pi/2\", \"-3*pi/4\" or \"90deg\"")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Number, E> {
                Ok(Number(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Number, E> {
                parse_number(v)
                    .map(Number)
                    .ok_or_else(|| E::invalid_value(serde::de::Unexpected::Str(v), &self))
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// Parses `"1.5"`, `"90deg"`, `"pi"`, `"-pi/2"`, `"3*pi/4"`, `"0.5pi"`.
pub fn parse_number(text: &str) -> Option<f64> {
    let t: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    if let Some(deg) = t.strip_suffix("deg") {
        return deg.parse::<f64>().ok().map(f64::to_radians);
    }
    let (numerator, denominator) = match t.split_once('/') {
        Some((n, d)) => (n, d.parse::<f64>().ok().filter(|d| *d != 0.0)?),
        None => (t.as_str(), 1.0),
    };
    let value = match numerator.strip_suffix("pi") {
        Some(coefficient) => {
            let coefficient = coefficient.strip_suffix('*').unwrap_or(coefficient);
            let c = match coefficient {
                "" | "+" => 1.0,
                "-" => -1.0,
                c => c.parse::<f64>().ok()?,
            };
            c * std::f64::consts::PI
        }
        None => numerator.parse::<f64>().ok()?,
    };
    Some(value / denominator)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    name: String,
    /// Free text for the file's readers; not used by the models.
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
    /// Where the parameters come from; not used by the models.
    #[serde(default)]
    #[allow(dead_code)]
    source: Option<String>,
    #[serde(default)]
    convention: Convention,
    #[serde(default)]
    base: Option<FrameEntry>,
    #[serde(default)]
    tool: Option<FrameEntry>,
    joints: Vec<JointEntry>,
    #[serde(default)]
    encoder: Option<EncoderEntry>,
    /// Gravity in the world frame (default [0, 0, -9.81]).
    #[serde(default)]
    gravity: Option<[Number; 3]>,
}

#[derive(Debug, Default, Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum Convention {
    #[default]
    Khalil,
    Dh,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameEntry {
    #[serde(default)]
    translation: Option<[Number; 3]>,
    #[serde(default)]
    rpy: Option<[Number; 3]>,
    #[serde(default)]
    theta_u: Option<[Number; 3]>,
    #[serde(default)]
    khalil: Option<KhalilFrame>,
}

/// The six-parameter frame of [1.44]/[1.46]:
/// `Rot(z, gamma) Trans(z, b) Rot(x, alpha) Trans(x, d) Rot(z, theta) Trans(z, r)`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct KhalilFrame {
    gamma: Number,
    b: Number,
    alpha: Number,
    d: Number,
    theta: Number,
    r: Number,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum JointTypeName {
    Revolute,
    Prismatic,
    Fixed,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointEntry {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    sigma: Option<i64>,
    #[serde(default, rename = "type")]
    joint_type: Option<JointTypeName>,
    #[serde(default)]
    beta: Option<Number>,
    #[serde(default)]
    alpha: Option<Number>,
    #[serde(default)]
    d: Option<Number>,
    #[serde(default)]
    a: Option<Number>,
    #[serde(default)]
    theta: Option<Number>,
    #[serde(default)]
    r: Option<Number>,
    #[serde(default)]
    limits: Option<[Number; 2]>,
    #[serde(default)]
    inertia: Option<InertiaEntry>,
    #[serde(default)]
    drive: Option<DriveEntry>,
}

/// Link inertial parameters: Khalil's ten standard parameters about O_j in R_j, or the mass,
/// centre of mass and inertia about the centre of mass in the description's link frame (the DH
/// frame for `convention = "dh"`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InertiaEntry {
    #[serde(default)]
    xx: Option<Number>,
    #[serde(default)]
    xy: Option<Number>,
    #[serde(default)]
    xz: Option<Number>,
    #[serde(default)]
    yy: Option<Number>,
    #[serde(default)]
    yz: Option<Number>,
    #[serde(default)]
    zz: Option<Number>,
    #[serde(default)]
    mx: Option<Number>,
    #[serde(default)]
    my: Option<Number>,
    #[serde(default)]
    mz: Option<Number>,
    #[serde(default)]
    m: Option<Number>,
    #[serde(default)]
    mass: Option<Number>,
    #[serde(default)]
    com: Option<[Number; 3]>,
    /// Tensor entries about the centre of mass, in the order [xx, yy, zz, xy, yz, xz].
    #[serde(default)]
    inertia_com: Option<[Number; 6]>,
}

/// Joint drive: joint-side values (Khalil) or motor-side ones (Corke's Jm, B, Tc with G).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DriveEntry {
    #[serde(default)]
    ia: Option<Number>,
    #[serde(default)]
    fs: Option<Coulomb>,
    #[serde(default)]
    fv: Option<Number>,
    #[serde(default)]
    offset: Option<Number>,
    #[serde(default)]
    gear_ratio: Option<Number>,
    #[serde(default)]
    motor_inertia: Option<Number>,
    #[serde(default)]
    motor_viscous: Option<Number>,
    #[serde(default)]
    motor_coulomb: Option<[Number; 2]>,
}

/// Coulomb friction: one level (symmetric) or `[at positive velocity, at negative velocity]`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum Coulomb {
    Symmetric(Number),
    Asymmetric([Number; 2]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EncoderEntry {
    #[serde(default)]
    kc: Option<Vec<Vec<Number>>>,
    #[serde(default)]
    gains: Option<Vec<Number>>,
    q0: Vec<Number>,
}

/// Builds error values that name the file.
struct Fields<'a> {
    path: &'a Path,
}

impl Fields<'_> {
    fn error(&self, field: impl Into<String>, problem: impl Into<String>) -> RobotError {
        RobotError::Field {
            path: self.path.to_path_buf(),
            field: field.into(),
            problem: problem.into(),
        }
    }

    fn finite(&self, field: impl Fn() -> String, value: Number) -> Result<f64, RobotError> {
        if value.0.is_finite() {
            Ok(value.0)
        } else {
            Err(self.error(field(), format!("must be a finite number, got {}", value.0)))
        }
    }

    fn required(
        &self,
        joint: usize,
        name: &str,
        value: Option<Number>,
        convention: Convention,
    ) -> Result<f64, RobotError> {
        let field = || format!("joints[{joint}].{name}");
        match value {
            Some(v) => self.finite(field, v),
            None => Err(self.error(
                field(),
                format!("missing (required by convention `{}`)", convention.name()),
            )),
        }
    }

    fn forbidden(
        &self,
        joint: usize,
        name: &str,
        value: Option<Number>,
        convention: Convention,
    ) -> Result<(), RobotError> {
        match value {
            None => Ok(()),
            Some(_) => Err(self.error(
                format!("joints[{joint}].{name}"),
                format!("not a parameter of convention `{}`", convention.name()),
            )),
        }
    }

    fn frame(&self, name: &str, entry: &Option<FrameEntry>) -> Result<Pose, RobotError> {
        let Some(entry) = entry else { return Ok(Pose::identity()) };
        let vector = |field: &str, v: &[Number; 3]| -> Result<Vector3<f64>, RobotError> {
            let mut out = Vector3::zeros();
            for (i, n) in v.iter().enumerate() {
                out[i] = self.finite(|| format!("{name}.{field}[{i}]"), *n)?;
            }
            Ok(out)
        };
        let orientations = [entry.rpy.is_some(), entry.theta_u.is_some(), entry.khalil.is_some()];
        if orientations.iter().filter(|&&b| b).count() > 1 {
            return Err(self.error(name, "give only one of `rpy`, `theta_u` and `khalil`"));
        }
        if let Some(k) = &entry.khalil {
            if entry.translation.is_some() {
                return Err(self.error(name, "`khalil` already holds the translation"));
            }
            let f = |field: &str, n: Number| self.finite(|| format!("{name}.khalil.{field}"), n);
            let z = |angle: f64, shift: f64| {
                Pose::from_parts(
                    Translation3::new(0.0, 0.0, shift),
                    Rotation3::from_axis_angle(&Vector3::z_axis(), angle),
                )
            };
            let x = MdhParameters::new(f("alpha", k.alpha)?, f("d", k.d)?, 0.0, 0.0).placement();
            return Ok(z(f("gamma", k.gamma)?, f("b", k.b)?)
                * x
                * z(f("theta", k.theta)?, f("r", k.r)?));
        }
        let translation = match &entry.translation {
            Some(t) => vector("translation", t)?,
            None => Vector3::zeros(),
        };
        let rotation = if let Some(rpy) = &entry.rpy {
            let v = vector("rpy", rpy)?;
            Rotation3::from_euler_angles(v.x, v.y, v.z)
        } else if let Some(tu) = &entry.theta_u {
            Rotation3::new(vector("theta_u", tu)?)
        } else {
            Rotation3::identity()
        };
        Ok(Pose::from_parts(Translation3::from(translation), rotation))
    }
}

impl Convention {
    fn name(self) -> &'static str {
        match self {
            Convention::Khalil => "khalil",
            Convention::Dh => "dh",
        }
    }
}

fn build(file: RobotFile, path: &Path) -> Result<Robot, RobotError> {
    let fields = Fields { path };
    if file.joints.is_empty() {
        return Err(fields.error("joints", "a robot needs at least one joint"));
    }
    let mut joints: Vec<Joint> = Vec::with_capacity(file.joints.len());
    let mut pending_fixed = Pose::identity();
    let mut dh_tail = (0.0, 0.0);
    for (i, entry) in file.joints.iter().enumerate() {
        let kind = joint_kind(&fields, i, entry)?;
        let name = entry.name.clone().unwrap_or_else(|| format!("joint{}", i + 1));
        let c = file.convention;
        let mdh = match c {
            Convention::Khalil => {
                fields.forbidden(i, "a", entry.a, c)?;
                let beta = match entry.beta {
                    Some(b) => fields.finite(|| format!("joints[{i}].beta"), b)?,
                    None => 0.0,
                };
                MdhParameters {
                    beta,
                    alpha: fields.required(i, "alpha", entry.alpha, c)?,
                    d: fields.required(i, "d", entry.d, c)?,
                    theta: fields.required(i, "theta", entry.theta, c)?,
                    r: fields.required(i, "r", entry.r, c)?,
                }
            }
            Convention::Dh => {
                fields.forbidden(i, "r", entry.r, c)?;
                fields.forbidden(i, "beta", entry.beta, c)?;
                let dh = DhParameters {
                    d: fields.required(i, "d", entry.d, c)?,
                    a: fields.required(i, "a", entry.a, c)?,
                    alpha: fields.required(i, "alpha", entry.alpha, c)?,
                    theta: fields.required(i, "theta", entry.theta, c)?,
                };
                // Regrouped as in Robot::from_standard_dh.
                let row = MdhParameters::new(dh_tail.0, dh_tail.1, dh.theta, dh.d);
                dh_tail = (dh.alpha, dh.a);
                row
            }
        };
        let Some(joint_type) = kind else {
            if entry.limits.is_some() {
                return Err(
                    fields.error(format!("joints[{i}].limits"), "a fixed frame has no limits")
                );
            }
            if entry.inertia.is_some() || entry.drive.is_some() {
                return Err(fields.error(
                    format!("joints[{i}]"),
                    "a fixed frame carries no inertia or drive: give them to the moving link it is fixed to",
                ));
            }
            // sigma = 2: a fixed frame, folded into what follows.
            let fixed = mdh.placement()
                * Pose::from_parts(
                    Translation3::new(0.0, 0.0, mdh.r),
                    Rotation3::from_axis_angle(&Vector3::z_axis(), mdh.theta),
                );
            pending_fixed *= fixed;
            continue;
        };
        let mut joint = Joint::from_mdh(name, joint_type, mdh);
        if pending_fixed != Pose::identity() {
            joint = joint.preceded_by(&pending_fixed);
            pending_fixed = Pose::identity();
        }
        if let Some([lo, hi]) = entry.limits {
            let lo = fields.finite(|| format!("joints[{i}].limits[0]"), lo)?;
            let hi = fields.finite(|| format!("joints[{i}].limits[1]"), hi)?;
            if lo > hi {
                return Err(fields.error(
                    format!("joints[{i}].limits"),
                    format!("lower limit {lo} is above upper limit {hi}"),
                ));
            }
            joint = joint.with_limits(lo, hi);
        }
        if let Some(inertia) = &entry.inertia {
            // The DH link frame j is this frame times Rot(x, alpha_j) Trans(x, a_j).
            let (alpha, a) = if c == Convention::Dh { dh_tail } else { (0.0, 0.0) };
            joint.inertia = link_inertia(&fields, i, inertia, alpha, a)?;
        }
        if let Some(drive) = &entry.drive {
            joint.drive = joint_drive(&fields, i, drive)?;
        }
        joints.push(joint);
    }
    if joints.is_empty() {
        return Err(fields.error("joints", "every joint is fixed: a robot needs a moving joint"));
    }
    let n = joints.len();
    let mut robot = Robot::new(file.name, joints);
    robot.base = fields.frame("base", &file.base)?;
    let dh_tool = MdhParameters::new(dh_tail.0, dh_tail.1, 0.0, 0.0).placement();
    robot.tool = pending_fixed * dh_tool * fields.frame("tool", &file.tool)?;
    if let Some(enc) = &file.encoder {
        robot.encoder = Some(encoder(&fields, enc, n)?);
    }
    if let Some(g) = &file.gravity {
        for (k, v) in g.iter().enumerate() {
            robot.gravity[k] = fields.finite(|| format!("gravity[{k}]"), *v)?;
        }
    }
    Ok(robot)
}

fn link_inertia(
    fields: &Fields,
    i: usize,
    entry: &InertiaEntry,
    dh_alpha: f64,
    dh_a: f64,
) -> Result<LinkInertia, RobotError> {
    let name = |f: &str| format!("joints[{i}].inertia.{f}");
    let num = |f: &str, v: Number| fields.finite(|| name(f), v);
    let khalil = [
        ("xx", entry.xx),
        ("xy", entry.xy),
        ("xz", entry.xz),
        ("yy", entry.yy),
        ("yz", entry.yz),
        ("zz", entry.zz),
        ("mx", entry.mx),
        ("my", entry.my),
        ("mz", entry.mz),
        ("m", entry.m),
    ];
    let any_khalil = khalil.iter().any(|(_, v)| v.is_some());
    let any_com = entry.mass.is_some() || entry.com.is_some() || entry.inertia_com.is_some();
    let inertia = match (any_khalil, any_com) {
        (true, true) => {
            return Err(fields.error(
                format!("joints[{i}].inertia"),
                "give Khalil's parameters (xx .. m) or mass/com/inertia_com, not both",
            ));
        }
        (false, false) => return Ok(LinkInertia::default()),
        (true, false) => {
            let mut k = [0.0; 10];
            for (slot, (f, v)) in k.iter_mut().zip(khalil) {
                *slot = match v {
                    Some(v) => num(f, v)?,
                    None => 0.0,
                };
            }
            LinkInertia::from_array(&k)
        }
        (false, true) => {
            let mass = match entry.mass {
                Some(m) => num("mass", m)?,
                None => {
                    return Err(fields.error(name("mass"), "missing (com and inertia_com need it)"));
                }
            };
            let mut com = Vector3::zeros();
            if let Some(c) = &entry.com {
                for (k, v) in c.iter().enumerate() {
                    com[k] = num(&format!("com[{k}]"), *v)?;
                }
            }
            let mut t = [0.0; 6];
            if let Some(values) = &entry.inertia_com {
                for (k, v) in values.iter().enumerate() {
                    t[k] = num(&format!("inertia_com[{k}]"), *v)?;
                }
            }
            let tensor =
                nalgebra::Matrix3::new(t[0], t[3], t[5], t[3], t[1], t[4], t[5], t[4], t[2]);
            LinkInertia::from_mass_com(mass, com, tensor)
        }
    };
    if inertia.m < 0.0 {
        return Err(fields.error(name("m"), format!("a mass cannot be negative ({})", inertia.m)));
    }
    if dh_alpha == 0.0 && dh_a == 0.0 {
        return Ok(inertia);
    }
    let rotation = Rotation3::from_axis_angle(&Vector3::x_axis(), dh_alpha);
    Ok(inertia.transformed(rotation.matrix(), &Vector3::new(dh_a, 0.0, 0.0)))
}

fn joint_drive(fields: &Fields, i: usize, entry: &DriveEntry) -> Result<JointDrive, RobotError> {
    let name = |f: &str| format!("joints[{i}].drive.{f}");
    let num = |f: &str, v: Option<Number>| -> Result<Option<f64>, RobotError> {
        v.map(|v| fields.finite(|| name(f), v)).transpose()
    };
    let both = |a: &str, b: &str| {
        fields.error(format!("joints[{i}].drive"), format!("give `{a}` or `{b}`, not both"))
    };
    let gear = num("gear_ratio", entry.gear_ratio)?.unwrap_or(1.0);
    if gear == 0.0 {
        return Err(fields.error(name("gear_ratio"), "cannot be zero"));
    }
    let mut drive = JointDrive::khalil(0.0, 0.0, 0.0);
    drive.gear_ratio = gear;
    drive.ia = match (num("ia", entry.ia)?, num("motor_inertia", entry.motor_inertia)?) {
        (Some(_), Some(_)) => return Err(both("ia", "motor_inertia")),
        (Some(ia), None) => ia,
        (None, Some(jm)) => gear * gear * jm,
        (None, None) => 0.0,
    };
    drive.viscous = match (num("fv", entry.fv)?, num("motor_viscous", entry.motor_viscous)?) {
        (Some(_), Some(_)) => return Err(both("fv", "motor_viscous")),
        (Some(fv), None) => fv,
        (None, Some(b)) => gear * gear * b,
        (None, None) => 0.0,
    };
    let (positive, negative) = match (&entry.fs, &entry.motor_coulomb) {
        (Some(_), Some(_)) => return Err(both("fs", "motor_coulomb")),
        (Some(Coulomb::Symmetric(fs)), None) => {
            let fs = fields.finite(|| name("fs"), *fs)?;
            (fs, -fs)
        }
        (Some(Coulomb::Asymmetric([p, n])), None) => {
            (fields.finite(|| name("fs[0]"), *p)?, fields.finite(|| name("fs[1]"), *n)?)
        }
        (None, Some([p, n])) => (
            gear.abs() * fields.finite(|| name("motor_coulomb[0]"), *p)?,
            gear.abs() * fields.finite(|| name("motor_coulomb[1]"), *n)?,
        ),
        (None, None) => (0.0, 0.0),
    };
    drive.coulomb_positive = positive;
    drive.coulomb_negative = negative;
    drive.offset = num("offset", entry.offset)?.unwrap_or(0.0);
    if drive.ia < 0.0 {
        return Err(fields.error(name("ia"), "a rotor inertia cannot be negative"));
    }
    Ok(drive)
}

fn joint_kind(
    fields: &Fields,
    i: usize,
    entry: &JointEntry,
) -> Result<Option<JointType>, RobotError> {
    let from_sigma = match entry.sigma {
        None => None,
        Some(0) => Some(JointTypeName::Revolute),
        Some(1) => Some(JointTypeName::Prismatic),
        Some(2) => Some(JointTypeName::Fixed),
        Some(s) => {
            return Err(fields.error(
                format!("joints[{i}].sigma"),
                format!("unknown joint type {s} (0 revolute, 1 prismatic, 2 fixed)"),
            ));
        }
    };
    let name = match (from_sigma, entry.joint_type) {
        (Some(a), Some(b)) if a != b => {
            return Err(fields.error(format!("joints[{i}]"), "`sigma` and `type` disagree"));
        }
        (Some(a), _) | (None, Some(a)) => a,
        (None, None) => {
            return Err(fields.error(
                format!("joints[{i}].sigma"),
                "missing: give `sigma` (0, 1, 2) or `type` (revolute, prismatic, fixed)",
            ));
        }
    };
    Ok(match name {
        JointTypeName::Revolute => Some(JointType::Revolute),
        JointTypeName::Prismatic => Some(JointType::Prismatic),
        JointTypeName::Fixed => None,
    })
}

fn encoder(fields: &Fields, entry: &EncoderEntry, n: usize) -> Result<EncoderMap, RobotError> {
    if entry.q0.len() != n {
        return Err(fields
            .error("encoder.q0", format!("has {} values for {n} moving joints", entry.q0.len())));
    }
    let q0 = DVector::from_iterator(n, entry.q0.iter().map(|v| v.0));
    let kc = match (&entry.kc, &entry.gains) {
        (Some(_), Some(_)) => return Err(fields.error("encoder", "give `kc` or `gains`, not both")),
        (None, None) => DMatrix::identity(n, n),
        (None, Some(g)) => {
            if g.len() != n {
                return Err(
                    fields.error("encoder.gains", format!("has {} values for {n} joints", g.len()))
                );
            }
            DMatrix::from_diagonal(&DVector::from_iterator(n, g.iter().map(|v| v.0)))
        }
        (Some(rows), None) => {
            if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                return Err(fields.error("encoder.kc", format!("must be {n} x {n}")));
            }
            DMatrix::from_fn(n, n, |i, j| rows[i][j].0)
        }
    };
    for (field, values) in [("encoder.q0", q0.as_slice()), ("encoder.kc", kc.as_slice())] {
        if values.iter().any(|v| !v.is_finite()) {
            return Err(fields.error(field, "must hold finite numbers"));
        }
    }
    if kc.clone().lu().determinant().abs() < 1e-12 {
        return Err(
            fields.error("encoder.kc", "is singular: encoder values could not be recovered")
        );
    }
    Ok(EncoderMap { kc, q0 })
}
