//! Calibration measurements (section 1.4.5) and the linearised system `DeltaY = W Delta xi + rho`
//! [1.60] they give.

use kinesight_spatial::{Pose, pose_error};
use nalgebra::{DMatrix, DVector, Matrix6xX, Vector3};

use super::differential::DifferentialData;
use super::{CalibrationError, CalibrationModel};

/// A measured tool pose at a joint configuration (section 1.4.5.1).
#[derive(Debug, Clone, PartialEq)]
pub struct PoseMeasurement {
    /// The joint values q.
    pub q: Vec<f64>,
    /// The measured `world_from_tool` (R_{-1} to R_{n+1}), `-1T^r_{n+1}`.
    pub world_from_tool: Pose,
}

/// A measured tool-point position at a joint configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionMeasurement {
    /// The joint values q.
    pub q: Vec<f64>,
    /// The measured position of the tool frame's origin in R_{-1} (m).
    pub position: Vector3<f64>,
}

/// Two configurations in which the real robot's tool is at the same location (autonomous
/// calibration [1.79]-[1.82]); for example two branches of the inverse geometric model of the
/// same pose (pitfall P8: independent random pairs give the wrong identifiability).
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigurationPair {
    /// q^a.
    pub a: Vec<f64>,
    /// q^b.
    pub b: Vec<f64>,
}

/// A known plane `normal . P = offset` in R_{-1} (the normalised form [1.84]
/// `a Px + b Py + c Pz + 1 = 0` is `normal = (a, b, c) / |(a, b, c)|`,
/// `offset = -1 / |(a, b, c)|`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// The plane's normal (any nonzero length; normalised when used).
    pub normal: Vector3<f64>,
    /// The signed distance of the plane from the origin of R_{-1} along the unit normal (m).
    pub offset: f64,
}

impl Plane {
    /// The plane `a Px + b Py + c Pz + 1 = 0` of [1.84] (it cannot contain the origin of R_{-1}).
    pub fn from_normalised(a: f64, b: f64, c: f64) -> Self {
        let norm = (a * a + b * b + c * c).sqrt();
        Self { normal: Vector3::new(a, b, c), offset: -1.0 / norm }
    }
}

/// A configuration in which the tool point touches plane `plane` (an index into the planes).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanePoint {
    /// Which plane.
    pub plane: usize,
    /// The joint values q.
    pub q: Vec<f64>,
}

/// The measurements of one calibration experiment, by method.
#[derive(Debug, Clone, PartialEq)]
pub enum Measurements {
    /// Full tool poses [1.73]-[1.78]: 6 equations per configuration,
    /// `[P^r - P^m; theta-u(R^r (R^m)^T)] = Psi Delta xi`.
    Poses(Vec<PoseMeasurement>),
    /// Tool positions only: 3 equations per configuration (the first 3 rows of Psi).
    Positions(Vec<PositionMeasurement>),
    /// Autonomous frame-frame [1.79]-[1.82]: 6 equations per pair,
    /// `f(q^a) - f(q^b) = [Psi(q^b) - Psi(q^a)] Delta xi`.
    FramePairs(Vec<ConfigurationPair>),
    /// Autonomous point-point: 3 equations per pair, `P(q^a) - P(q^b) = [Psi_p(q^b) - Psi_p(q^a)]
    /// Delta xi`.
    PointPairs(Vec<ConfigurationPair>),
    /// Points on known planes [1.83]-[1.86]: 1 equation per point,
    /// `n^T Psi_p Delta xi = offset - n^T P`.
    PlanePoints {
        /// The planes (fully known).
        planes: Vec<Plane>,
        /// The contacts.
        points: Vec<PlanePoint>,
    },
    /// Points on planes of known normal but unknown offset d' (removed by differences): for each
    /// plane, every point after that plane's first gives `n^T [Psi_p(q_k) - Psi_p(q_1)] Delta xi =
    /// -n^T (P_k - P_1)`. (The differenced residuals are correlated, which the statistics of [1.68]
    /// ignore.)
    PlaneDifferences {
        /// The planes' normals (any nonzero length).
        normals: Vec<Vector3<f64>>,
        /// The contacts.
        points: Vec<PlanePoint>,
    },
}

/// Row weights: each position-like row (m) is multiplied by `position`, each orientation row (rad)
/// by `orientation`. With weights `1/sigma` of the measurement noise, `C_rho = I` and the
/// statistics [1.68]-[1.71] hold for mixed noise levels. Default: 1 and 1 (the book's unweighted
/// least squares).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowWeights {
    /// Weight of position (and plane-distance) rows.
    pub position: f64,
    /// Weight of orientation rows.
    pub orientation: f64,
}

impl Default for RowWeights {
    fn default() -> Self {
        Self { position: 1.0, orientation: 1.0 }
    }
}

/// Residual statistics of a parameter vector on a set of measurements (for validation on
/// configurations not used for identification).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualSummary {
    /// Number of measurements (configurations, pairs or points).
    pub count: usize,
    /// Root mean square of the position-error norms (m); plane distances for plane methods.
    pub position_rms: f64,
    /// Largest position-error norm (m).
    pub position_max: f64,
    /// Root mean square of the orientation-error norms (rad), for pose and frame-pair methods.
    pub orientation_rms: Option<f64>,
    /// Largest orientation-error norm (rad).
    pub orientation_max: Option<f64>,
}

impl Measurements {
    /// The number of scalar equations r (rows of W).
    pub fn rows(&self) -> usize {
        match self {
            Measurements::Poses(m) => 6 * m.len(),
            Measurements::Positions(m) => 3 * m.len(),
            Measurements::FramePairs(m) => 6 * m.len(),
            Measurements::PointPairs(m) => 3 * m.len(),
            Measurements::PlanePoints { points, .. } => points.len(),
            Measurements::PlaneDifferences { normals, points } => {
                let mut counts = vec![0usize; normals.len()];
                for p in points {
                    if let Some(c) = counts.get_mut(p.plane) {
                        *c += 1;
                    }
                }
                counts.iter().map(|c| c.saturating_sub(1)).sum()
            }
        }
    }

    /// The number of measurements (configurations, pairs or points).
    pub fn len(&self) -> usize {
        match self {
            Measurements::Poses(m) => m.len(),
            Measurements::Positions(m) => m.len(),
            Measurements::FramePairs(m) | Measurements::PointPairs(m) => m.len(),
            Measurements::PlanePoints { points, .. }
            | Measurements::PlaneDifferences { points, .. } => points.len(),
        }
    }

    /// Whether there are no measurements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks every measurement: joint-vector lengths, finiteness, plane indices and normals.
    pub fn check(&self, model: &CalibrationModel) -> Result<(), CalibrationError> {
        let robot = model.nominal_robot();
        let joints = |index: usize, q: &[f64]| {
            robot
                .check_joints(q)
                .map_err(|e| CalibrationError::Measurement { index, problem: e.to_string() })
        };
        let finite = |index: usize, mut values: std::slice::Iter<'_, f64>, what: &str| {
            if values.all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(CalibrationError::Measurement {
                    index,
                    problem: format!("the {what} contains a non-finite value"),
                })
            }
        };
        let normal_ok = |index: usize, n: &Vector3<f64>| {
            if n.iter().all(|v| v.is_finite()) && n.norm() > 0.0 {
                Ok(())
            } else {
                Err(CalibrationError::Measurement {
                    index,
                    problem: format!("plane {index}: the normal must be finite and nonzero"),
                })
            }
        };
        match self {
            Measurements::Poses(m) => {
                for (i, p) in m.iter().enumerate() {
                    joints(i, &p.q)?;
                    let t = &p.world_from_tool;
                    finite(i, t.translation.vector.as_slice().iter(), "measured pose")?;
                    finite(i, t.rotation.matrix().as_slice().iter(), "measured pose")?;
                }
            }
            Measurements::Positions(m) => {
                for (i, p) in m.iter().enumerate() {
                    joints(i, &p.q)?;
                    finite(i, p.position.as_slice().iter(), "measured position")?;
                }
            }
            Measurements::FramePairs(m) | Measurements::PointPairs(m) => {
                for (i, p) in m.iter().enumerate() {
                    joints(i, &p.a)?;
                    joints(i, &p.b)?;
                }
            }
            Measurements::PlanePoints { planes, points } => {
                for (i, p) in planes.iter().enumerate() {
                    normal_ok(i, &p.normal)?;
                    if !p.offset.is_finite() {
                        return Err(CalibrationError::Measurement {
                            index: i,
                            problem: format!("plane {i}: the offset is not finite"),
                        });
                    }
                }
                check_points(points, planes.len(), joints)?;
            }
            Measurements::PlaneDifferences { normals, points } => {
                for (i, n) in normals.iter().enumerate() {
                    normal_ok(i, n)?;
                }
                check_points(points, normals.len(), joints)?;
            }
        }
        Ok(())
    }
}

fn check_points(
    points: &[PlanePoint],
    planes: usize,
    joints: impl Fn(usize, &[f64]) -> Result<(), CalibrationError>,
) -> Result<(), CalibrationError> {
    for (i, p) in points.iter().enumerate() {
        if p.plane >= planes {
            return Err(CalibrationError::Measurement {
                index: i,
                problem: format!("plane index {} but there are {planes} planes", p.plane),
            });
        }
        joints(i, &p.q)?;
    }
    Ok(())
}

/// Reusable buffers for assembling W and DeltaY.
pub(crate) struct Assembler<'m> {
    model: &'m CalibrationModel,
    data: DifferentialData,
    psi_a: Matrix6xX<f64>,
    psi_b: Matrix6xX<f64>,
    weights: RowWeights,
}

impl<'m> Assembler<'m> {
    pub(crate) fn new(model: &'m CalibrationModel, weights: RowWeights) -> Self {
        Self {
            weights,
            model,
            data: model.differential_data(),
            psi_a: Matrix6xX::zeros(model.len()),
            psi_b: Matrix6xX::zeros(model.len()),
        }
    }

    /// Fills `w` (rows x columns.len()) and `dy` (rows) at `xi`; returns the sum of squares of the
    /// unweighted position errors and orientation errors per measurement for summaries.
    /// The measurements must have been checked.
    pub(crate) fn assemble(
        &mut self,
        xi: &DVector<f64>,
        measurements: &Measurements,
        columns: &[usize],
        w: &mut DMatrix<f64>,
        dy: &mut DVector<f64>,
        mut per_measurement: Option<&mut Vec<(f64, Option<f64>)>>,
    ) {
        let model = self.model;
        let weights = self.weights;
        let mut row = 0;
        let put_rows = |w: &mut DMatrix<f64>,
                        dy: &mut DVector<f64>,
                        row: usize,
                        psi_rows: &dyn Fn(usize, usize) -> f64,
                        e: &[f64],
                        weight: &dyn Fn(usize) -> f64| {
            for (k, ek) in e.iter().enumerate() {
                let s = weight(k);
                dy[row + k] = s * ek;
                for (c, &col) in columns.iter().enumerate() {
                    w[(row + k, c)] = s * psi_rows(k, col);
                }
            }
        };
        let pose_weight = |k: usize| {
            if k < 3 { weights.position } else { weights.orientation }
        };
        let pos_weight = |_k: usize| weights.position;
        match measurements {
            Measurements::Poses(m) => {
                for p in m {
                    let pose = model.psi_unchecked(xi, &p.q, &mut self.data, &mut self.psi_a);
                    let e = pose_error(&p.world_from_tool, &pose); // [1.75]-[1.77]
                    let psi = &self.psi_a;
                    put_rows(w, dy, row, &|k, c| psi[(k, c)], e.as_slice(), &pose_weight);
                    row += 6;
                    if let Some(v) = per_measurement.as_deref_mut() {
                        v.push((e.fixed_rows::<3>(0).norm(), Some(e.fixed_rows::<3>(3).norm())));
                    }
                }
            }
            Measurements::Positions(m) => {
                for p in m {
                    let pose = model.psi_unchecked(xi, &p.q, &mut self.data, &mut self.psi_a);
                    let e = p.position - pose.translation.vector;
                    let psi = &self.psi_a;
                    put_rows(w, dy, row, &|k, c| psi[(k, c)], e.as_slice(), &pos_weight);
                    row += 3;
                    if let Some(v) = per_measurement.as_deref_mut() {
                        v.push((e.norm(), None));
                    }
                }
            }
            Measurements::FramePairs(m) | Measurements::PointPairs(m) => {
                let frames = matches!(measurements, Measurements::FramePairs(_));
                for p in m {
                    let pa = model.psi_unchecked(xi, &p.a, &mut self.data, &mut self.psi_a);
                    let pb = model.psi_unchecked(xi, &p.b, &mut self.data, &mut self.psi_b);
                    // f(q^a) - f(q^b) = [Psi(q^b) - Psi(q^a)] Delta xi  [1.79]-[1.82]
                    let e = pose_error(&pa, &pb);
                    let (a, b) = (&self.psi_a, &self.psi_b);
                    let diff = |k: usize, c: usize| b[(k, c)] - a[(k, c)];
                    if frames {
                        put_rows(w, dy, row, &diff, e.as_slice(), &pose_weight);
                        row += 6;
                    } else {
                        put_rows(w, dy, row, &diff, &e.as_slice()[..3], &pos_weight);
                        row += 3;
                    }
                    if let Some(v) = per_measurement.as_deref_mut() {
                        let o = frames.then(|| e.fixed_rows::<3>(3).norm());
                        v.push((e.fixed_rows::<3>(0).norm(), o));
                    }
                }
            }
            Measurements::PlanePoints { planes, points } => {
                for p in points {
                    let plane = planes[p.plane];
                    let n = plane.normal / plane.normal.norm();
                    let pose = model.psi_unchecked(xi, &p.q, &mut self.data, &mut self.psi_a);
                    // [1.86] with a unit normal: n^T Psi_p Delta xi = offset - n^T P
                    let e = plane.offset - n.dot(&pose.translation.vector);
                    let psi = &self.psi_a;
                    let row_of = |_k: usize, c: usize| n.dot(&psi.fixed_view::<3, 1>(0, c));
                    put_rows(w, dy, row, &row_of, &[e], &pos_weight);
                    row += 1;
                    if let Some(v) = per_measurement.as_deref_mut() {
                        v.push((e.abs(), None));
                    }
                }
            }
            Measurements::PlaneDifferences { normals, points } => {
                // the first point of each plane is the reference of its differences
                let mut first: Vec<Option<(Vector3<f64>, Matrix6xX<f64>)>> =
                    vec![None; normals.len()];
                for p in points {
                    let n = normals[p.plane] / normals[p.plane].norm();
                    let pose = model.psi_unchecked(xi, &p.q, &mut self.data, &mut self.psi_a);
                    let position = pose.translation.vector;
                    match &first[p.plane] {
                        None => first[p.plane] = Some((position, self.psi_a.clone())),
                        Some((p1, psi1)) => {
                            let e = -n.dot(&(position - p1));
                            let psi = &self.psi_a;
                            let row_of = |_k: usize, c: usize| {
                                n.dot(
                                    &(psi.fixed_view::<3, 1>(0, c) - psi1.fixed_view::<3, 1>(0, c)),
                                )
                            };
                            put_rows(w, dy, row, &row_of, &[e], &pos_weight);
                            row += 1;
                            if let Some(v) = per_measurement.as_deref_mut() {
                                v.push((e.abs(), None));
                            }
                        }
                    }
                }
            }
        }
        debug_assert_eq!(row, dy.len());
    }
}

impl CalibrationModel {
    /// The linearised system [1.60] at `xi`: the observation matrix W (r x N_par, all parameters,
    /// unweighted) and the error vector DeltaY, so that `DeltaY = W Delta xi + rho`.
    pub fn observation_matrix(
        &self,
        xi: &DVector<f64>,
        measurements: &Measurements,
    ) -> Result<(DMatrix<f64>, DVector<f64>), CalibrationError> {
        self.check_parameters(xi)?;
        measurements.check(self)?;
        let rows = measurements.rows();
        let columns: Vec<usize> = (0..self.len()).collect();
        let mut w = DMatrix::zeros(rows, self.len());
        let mut dy = DVector::zeros(rows);
        Assembler::new(self, RowWeights::default()).assemble(
            xi,
            measurements,
            &columns,
            &mut w,
            &mut dy,
            None,
        );
        Ok((w, dy))
    }

    /// Residual statistics of the parameters `xi` on `measurements` (e.g. configurations not used
    /// for identification): position and orientation error norms, unweighted.
    pub fn residual_summary(
        &self,
        xi: &DVector<f64>,
        measurements: &Measurements,
    ) -> Result<ResidualSummary, CalibrationError> {
        self.check_parameters(xi)?;
        measurements.check(self)?;
        let rows = measurements.rows();
        let mut w = DMatrix::zeros(rows, 0);
        let mut dy = DVector::zeros(rows);
        let mut per = Vec::with_capacity(measurements.len());
        Assembler::new(self, RowWeights::default()).assemble(
            xi,
            measurements,
            &[],
            &mut w,
            &mut dy,
            Some(&mut per),
        );
        Ok(summarise(&per))
    }
}

pub(crate) fn summarise(per: &[(f64, Option<f64>)]) -> ResidualSummary {
    let count = per.len();
    let rms = |it: &mut dyn Iterator<Item = f64>| {
        let (s, k) = it.fold((0.0, 0usize), |(s, k), v| (s + v * v, k + 1));
        if k == 0 { 0.0 } else { (s / k as f64).sqrt() }
    };
    let position_rms = rms(&mut per.iter().map(|p| p.0));
    let position_max = per.iter().map(|p| p.0).fold(0.0, f64::max);
    let has_o = per.first().is_some_and(|p| p.1.is_some());
    let orientation_rms = has_o.then(|| rms(&mut per.iter().filter_map(|p| p.1)));
    let orientation_max = has_o.then(|| per.iter().filter_map(|p| p.1).fold(0.0, f64::max));
    ResidualSummary { count, position_rms, position_max, orientation_rms, orientation_max }
}
