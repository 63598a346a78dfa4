//! Features and their desired values built from the scenario's 3-D model.

use kinesight_camera::Intrinsics;
use kinesight_spatial::Pose;
use nalgebra::Vector3;

use super::spec::*;
use crate::error::ServoError;
use crate::feature::model::{Circle3d, Cylinder3d, Line3d, Sphere3d};
use crate::feature::{
    DepthFeature, EllipseFeature, ImagePoint, LineFeature, MomentFeature, MomentKind, PixelPoint,
    Point3dFeature, PolarPoint, RotationKind, SegmentFeature, Selection, ThetaUFeature,
    TranslationFeature, TranslationKind, VisualFeature, cylinder_limbs,
};

pub(super) fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

pub(super) fn spec_selection(spec: &FeatureSpec) -> Selection {
    match spec {
        FeatureSpec::Points { selection: Some(s), .. }
        | FeatureSpec::Point3d { selection: Some(s), .. }
        | FeatureSpec::ThetaU { selection: Some(s), .. }
        | FeatureSpec::Translation { selection: Some(s), .. } => Selection::of(s),
        _ => Selection::ALL,
    }
}

pub(super) fn rotation_kind(s: &str) -> Result<RotationKind, ServoError> {
    match s {
        "cdRc" => Ok(RotationKind::DesiredFromCurrent),
        "cRcd" => Ok(RotationKind::CurrentFromDesired),
        other => Err(ServoError::InvalidParameter {
            name: "rotation",
            reason: format!("{other:?}: expected \"cdRc\" or \"cRcd\""),
        }),
    }
}

pub(super) fn translation_kind(s: &str) -> Result<TranslationKind, ServoError> {
    match s {
        "cdMc" => Ok(TranslationKind::DesiredFromCurrent),
        "cMcd" => Ok(TranslationKind::CurrentFromDesired),
        "cMo" => Ok(TranslationKind::ObjectInCamera),
        "oMc" => Ok(TranslationKind::CameraInObject),
        other => Err(ServoError::InvalidParameter {
            name: "translation",
            reason: format!("{other:?}: expected \"cdMc\", \"cMcd\", \"cMo\" or \"oMc\""),
        }),
    }
}

pub(super) fn sphere_moment_features(
    c_m_o: &Pose,
    center: &[f64; 3],
    radius: f64,
) -> Result<Vec<VisualFeature>, ServoError> {
    let e = EllipseFeature::from_sphere(c_m_o, &Sphere3d { center: v3(center), radius })?;
    let m = e.moments()?;
    Ok(vec![
        MomentFeature::new(MomentKind::Area, m, e.plane)?.into(),
        MomentFeature::new(MomentKind::Centroid, m, e.plane)?.into(),
    ])
}

pub(super) fn polygon_kinds(
    features: &[String],
    vertices: &[Vector3<f64>],
    desired_pose: &Pose,
    desired_depth: Option<f64>,
) -> Result<Vec<MomentKind>, ServoError> {
    let need_desired = features.iter().any(|f| f == "an" || f == "xn");
    let (area_desired, depth_desired) = if need_desired {
        let z = desired_depth.ok_or(ServoError::InvalidParameter {
            name: "desired_depth",
            reason: "needed by an / xn".into(),
        })?;
        let (m, _) = crate::feature::ImageMoments::from_polygon_model(desired_pose, vertices, 3)?;
        (m.area(), z)
    } else {
        (1.0, 1.0)
    };
    features
        .iter()
        .map(|f| match f.as_str() {
            "a" => Ok(MomentKind::Area),
            "xg" => Ok(MomentKind::Centroid),
            "alpha" => Ok(MomentKind::Orientation),
            "an" => Ok(MomentKind::AreaNormalized { area_desired, depth_desired }),
            "xn" => Ok(MomentKind::CentroidNormalized { area_desired, depth_desired }),
            other => Err(ServoError::InvalidParameter {
                name: "polygon moment feature",
                reason: format!("{other:?}: expected a, xg, alpha, an or xn"),
            }),
        })
        .collect()
}

/// The features of a spec seen from `c_m_o` (the desired pose is needed by the
/// displacement-based features).
pub(super) fn build(
    spec: &FeatureSpec,
    c_m_o: &Pose,
    desired_pose: &Pose,
) -> Result<Vec<VisualFeature>, ServoError> {
    Ok(match spec {
        FeatureSpec::Points { points, .. } => points
            .iter()
            .map(|p| ImagePoint::from_model(c_m_o, &v3(p)).map(Into::into))
            .collect::<Result<_, _>>()?,
        FeatureSpec::PixelPoints { points, intrinsics } => {
            let k = Intrinsics::new(intrinsics[0], intrinsics[1], intrinsics[2], intrinsics[3]);
            points
                .iter()
                .map(|p| PixelPoint::from_model(c_m_o, &v3(p), k).map(Into::into))
                .collect::<Result<_, _>>()?
        }
        FeatureSpec::PolarPoints { points } => points
            .iter()
            .map(|p| PolarPoint::from_model(c_m_o, &v3(p)).map(Into::into))
            .collect::<Result<_, _>>()?,
        FeatureSpec::Point3d { point, .. } => {
            vec![Point3dFeature::from_model(c_m_o, &v3(point))?.into()]
        }
        FeatureSpec::DepthLog { point } => {
            let zd = (desired_pose.rotation * v3(point) + desired_pose.translation.vector).z;
            vec![DepthFeature::from_model(c_m_o, &v3(point), zd)?.into()]
        }
        FeatureSpec::ThetaU { rotation, .. } => {
            vec![ThetaUFeature::from_model(rotation_kind(rotation)?, c_m_o, desired_pose)?.into()]
        }
        FeatureSpec::Translation { translation, .. } => {
            vec![
                TranslationFeature::from_model(
                    translation_kind(translation)?,
                    c_m_o,
                    desired_pose,
                )?
                .into(),
            ]
        }
        FeatureSpec::Lines { lines } => lines
            .iter()
            .map(|l| {
                LineFeature::from_model(c_m_o, &Line3d::new(v3(&l.point), v3(&l.direction))?)
                    .map(Into::into)
            })
            .collect::<Result<_, _>>()?,
        FeatureSpec::Cylinder { point, direction, radius } => {
            let [a, b] = cylinder_limbs(
                c_m_o,
                &Cylinder3d { point: v3(point), direction: v3(direction), radius: *radius },
            )?;
            vec![a.into(), b.into()]
        }
        FeatureSpec::Circle { center, normal, radius } => {
            vec![
                EllipseFeature::from_circle(
                    c_m_o,
                    &Circle3d { center: v3(center), normal: v3(normal), radius: *radius },
                )?
                .into(),
            ]
        }
        FeatureSpec::Sphere { center, radius } => vec![
            EllipseFeature::from_sphere(c_m_o, &Sphere3d { center: v3(center), radius: *radius })?
                .into(),
        ],
        FeatureSpec::SphereMoments { center, radius, .. } => {
            sphere_moment_features(c_m_o, center, *radius)?
        }
        FeatureSpec::Segments { segments, normalized } => segments
            .iter()
            .map(|[a, b]| {
                SegmentFeature::from_model(c_m_o, &v3(a), &v3(b), *normalized).map(Into::into)
            })
            .collect::<Result<_, _>>()?,
        FeatureSpec::PolygonMoments { vertices, features, desired_depth } => {
            let vs: Vec<Vector3<f64>> = vertices.iter().map(v3).collect();
            let kinds = polygon_kinds(features, &vs, desired_pose, *desired_depth)?;
            kinds
                .into_iter()
                .map(|k| MomentFeature::from_polygon_model(k, c_m_o, &vs).map(Into::into))
                .collect::<Result<_, _>>()?
        }
    })
}

/// The desired features of a spec.
pub(super) fn build_desired(
    spec: &FeatureSpec,
    desired_pose: &Pose,
) -> Result<Vec<VisualFeature>, ServoError> {
    Ok(match spec {
        FeatureSpec::Points { desired: Some(d), points, .. } => {
            if d.len() != points.len() {
                return Err(ServoError::Dimension {
                    what: "desired points",
                    expected: points.len(),
                    got: d.len(),
                });
            }
            d.iter()
                .map(|p| ImagePoint::new(p[0], p[1], p[2]).map(Into::into))
                .collect::<Result<_, _>>()?
        }
        FeatureSpec::Point3d { desired: Some(d), .. } => vec![Point3dFeature::new(v3(d))?.into()],
        FeatureSpec::DepthLog { point } => {
            let p = ImagePoint::from_model(desired_pose, &v3(point))?;
            vec![DepthFeature::desired(p.x, p.y, p.z)?.into()]
        }
        FeatureSpec::ThetaU { rotation, .. } => {
            vec![ThetaUFeature::zero(rotation_kind(rotation)?).into()]
        }
        FeatureSpec::Translation { translation, .. } => {
            let kind = translation_kind(translation)?;
            match kind {
                TranslationKind::DesiredFromCurrent | TranslationKind::CurrentFromDesired => {
                    vec![TranslationFeature::zero(kind).into()]
                }
                _ => vec![TranslationFeature::from_model(kind, desired_pose, desired_pose)?.into()],
            }
        }
        FeatureSpec::SphereMoments { center, radius, desired_depth: Some(z) } => {
            // the sphere centred on the optical axis at distance z
            let pose = Pose::from_parts(
                nalgebra::Translation3::new(0.0, 0.0, *z)
                    * nalgebra::Translation3::from(-v3(center)),
                nalgebra::Rotation3::identity(),
            );
            sphere_moment_features(&pose, center, *radius)?
        }
        other => build(other, desired_pose, desired_pose)?,
    })
}
