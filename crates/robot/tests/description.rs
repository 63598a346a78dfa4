//! Robot description files and URDF import: shipped robots load, bad files name the field,
//! URDF chains give the same forward model as their tables.

use std::path::Path;

use kinesight_robot::{JointType, Robot, RobotError, description, urdf};
use nalgebra::{Rotation3, Translation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const CALIB: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../calib/robots");

fn parse(text: &str) -> Result<Robot, RobotError> {
    description::from_toml_str(text, Path::new("test.toml"))
}

fn error_text(text: &str) -> String {
    parse(text).expect_err("the file should be rejected").to_string()
}

const GOOD_JOINT: &str = "[[joints]]\nsigma = 0\nalpha = 0\nd = 0\ntheta = 0\nr = 0\n";

#[test]
fn every_shipped_robot_loads_by_name_and_by_path() {
    for (name, _) in description::SHIPPED {
        let by_name = description::load(name).unwrap();
        let by_path = description::load(&format!("{CALIB}/{name}.toml")).unwrap();
        assert_eq!(by_name, by_path);
        assert!(by_name.dof() >= 2);
    }
    assert_eq!(description::load("RX-90").unwrap().dof(), 6);
    assert_eq!(description::load("panda").unwrap().dof(), 7);
}

#[test]
fn unknown_robot_lists_the_shipped_ones() {
    let e = description::load("nonexistent-robot").unwrap_err().to_string();
    assert!(e.contains("nonexistent-robot") && e.contains("rx90") && e.contains("panda"), "{e}");
}

#[test]
fn missing_field_is_named() {
    let e = error_text("name = \"x\"\n[[joints]]\nsigma = 0\nalpha = 0\nd = 0\ntheta = 0\n");
    assert!(e.contains("test.toml") && e.contains("joints[0].r") && e.contains("missing"), "{e}");
    let e = error_text(GOOD_JOINT);
    assert!(e.contains("name"), "{e}");
}

#[test]
fn wrong_type_is_named() {
    let e = error_text(
        "name = \"x\"\n[[joints]]\nsigma = 0\nalpha = \"ninety\"\nd = 0\ntheta = 0\nr = 0\n",
    );
    assert!(e.contains("joints[0].alpha") && e.contains("ninety"), "{e}");
    let e = error_text(
        "name = \"x\"\n[[joints]]\nsigma = 0\nalpha = [1, 2]\nd = 0\ntheta = 0\nr = 0\n",
    );
    assert!(e.contains("joints[0].alpha"), "{e}");
}

#[test]
fn unknown_joint_type_is_named() {
    let e = error_text("name = \"x\"\n[[joints]]\nsigma = 3\nalpha = 0\nd = 0\ntheta = 0\nr = 0\n");
    assert!(e.contains("joints[0].sigma") && e.contains("unknown joint type 3"), "{e}");
    let e = error_text(
        "name = \"x\"\n[[joints]]\ntype = \"spherical\"\nalpha = 0\nd = 0\ntheta = 0\nr = 0\n",
    );
    assert!(e.contains("joints[0].type") && e.contains("spherical"), "{e}");
}

#[test]
fn nan_and_infinite_values_are_named() {
    let e = error_text(&format!(
        "name = \"x\"\n{GOOD_JOINT}{}",
        GOOD_JOINT.replace("d = 0", "d = nan")
    ));
    assert!(e.contains("joints[1].d") && e.contains("finite"), "{e}");
    let e = error_text(&format!("name = \"x\"\n[tool]\ntranslation = [0, inf, 0]\n{GOOD_JOINT}"));
    assert!(e.contains("tool.translation[1]"), "{e}");
}

#[test]
fn unknown_fields_and_inverted_limits_are_rejected() {
    let e =
        error_text(&format!("name = \"x\"\n{}", GOOD_JOINT.replace("r = 0", "r = 0\nlenght = 1")));
    assert!(e.contains("lenght"), "{e}");
    let e = error_text(&format!("name = \"x\"\n{}limits = [1, -1]\n", GOOD_JOINT));
    assert!(e.contains("joints[0].limits") && e.contains("above"), "{e}");
    let e = error_text(
        "name = \"x\"\nconvention = \"dh\"\n[[joints]]\nsigma = 0\nalpha = 0\nd = 0\ntheta = 0\nr = 0\n",
    );
    assert!(e.contains("joints[0].r") && e.contains("dh"), "{e}");
}

#[test]
fn numbers_accept_pi_and_degrees() {
    use std::f64::consts::PI;
    for (text, value) in [
        ("pi/2", PI / 2.0),
        ("-pi/2", -PI / 2.0),
        ("3*pi/4", 0.75 * PI),
        ("90deg", PI / 2.0),
        ("-2.5", -2.5),
        ("pi", PI),
    ] {
        let parsed = description::parse_number(text).unwrap();
        assert!((parsed - value).abs() < 1e-15, "{text}");
    }
    assert!(description::parse_number("pi/0").is_none());
    assert!(description::parse_number("two").is_none());
}

#[test]
fn fixed_frames_fold_into_the_chain() {
    // A fixed frame (sigma = 2) between two joints, and one after the last, change nothing in the
    // forward model compared with the same transforms written as base, placement and tool.
    let with_fixed = parse(&format!(
        "name = \"x\"\n{GOOD_JOINT}[[joints]]\nsigma = 2\nalpha = 0.3\nd = 0.2\ntheta = 0.1\nr = 0.4\n\
         [[joints]]\nsigma = 1\nalpha = 0.5\nd = 0.1\ntheta = 0.2\nr = 0\n\
         [[joints]]\nsigma = 2\nalpha = 0\nd = 0\ntheta = 0\nr = 0.25\n"
    ))
    .unwrap();
    assert_eq!(with_fixed.dof(), 2);
    assert_eq!(with_fixed.joints()[1].joint_type, JointType::Prismatic);
    let z = |theta: f64, r: f64| {
        kinesight_spatial::Pose::from_parts(
            Translation3::new(0.0, 0.0, r),
            Rotation3::from_axis_angle(&Vector3::z_axis(), theta),
        )
    };
    let x =
        |alpha: f64, d: f64| kinesight_robot::MdhParameters::new(alpha, d, 0.0, 0.0).placement();
    let q = [0.7, 0.15];
    let expected =
        z(q[0], 0.0) * x(0.3, 0.2) * z(0.1, 0.4) * x(0.5, 0.1) * z(0.2, q[1]) * z(0.0, 0.25);
    let t = with_fixed.tool_pose(&q).unwrap();
    assert!((t.to_homogeneous() - expected.to_homogeneous()).abs().max() < 1e-15);
}

#[test]
fn encoder_mapping_round_trips() {
    let robot = parse(&format!(
        "name = \"x\"\n{GOOD_JOINT}{GOOD_JOINT}[encoder]\nkc = [[0.01, 0], [0.01, -0.02]]\nq0 = [0.1, -0.2]\n"
    ))
    .unwrap();
    let map = robot.encoder.as_ref().unwrap();
    let q = map.joints_from_encoders(&[100.0, 50.0]).unwrap();
    assert!((q[0] - 1.1).abs() < 1e-12 && (q[1] - (1.0 - 1.0 - 0.2)).abs() < 1e-12);
    let qc = map.encoders_from_joints(q.as_slice()).unwrap();
    assert!((qc[0] - 100.0).abs() < 1e-9 && (qc[1] - 50.0).abs() < 1e-9);
    let e = error_text(&format!("name = \"x\"\n{GOOD_JOINT}[encoder]\nq0 = [0, 0]\n"));
    assert!(e.contains("encoder.q0"), "{e}");
}

#[test]
fn panda_urdf_matches_its_table() {
    let table = description::load("panda").unwrap();
    let urdf = description::load(&format!("{CALIB}/panda.urdf")).unwrap();
    assert_eq!(urdf.dof(), 7);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..1000 {
        let q: Vec<f64> = (0..7).map(|_| rng.random_range(-3.0..3.0)).collect();
        let a = table.tool_pose(&q).unwrap().to_homogeneous();
        let b = urdf.tool_pose(&q).unwrap().to_homogeneous();
        assert!((a - b).abs().max() < 1e-12, "q = {q:?}");
    }
    for (a, b) in table.joints().iter().zip(urdf.joints()) {
        assert_eq!(a.limits, b.limits);
    }
}

/// A chain with axes along x, -y and a tilted direction, against the URDF semantics computed
/// directly: each joint is origin * Rot(axis, q) (or Trans(axis, q)).
#[test]
fn urdf_with_arbitrary_axes_matches_direct_product() {
    let text = r#"<robot name="axes">
      <link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="e"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/><axis xyz="1 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="j2" type="continuous"><parent link="b"/><child link="c"/>
        <origin xyz="0 0.4 0" rpy="0 0 0"/><axis xyz="0 -1 0"/></joint>
      <joint name="j3" type="prismatic"><parent link="c"/><child link="d"/>
        <origin xyz="0.3 0 0" rpy="-0.5 0 1"/><axis xyz="1 1 1"/>
        <limit lower="0" upper="0.5" effort="1" velocity="1"/></joint>
      <joint name="j4" type="revolute"><parent link="d"/><child link="e"/>
        <origin xyz="0 0 0.2" rpy="3.1 -0.4 0"/><axis xyz="0 0 -1"/>
        <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
    </robot>"#;
    let robot = urdf::from_urdf_str(text, None, Path::new("axes.urdf")).unwrap();
    assert_eq!(robot.dof(), 4);
    assert_eq!(robot.joints()[2].joint_type, JointType::Prismatic);
    assert!(robot.joints()[1].limits.is_none());
    // (x, y, z, roll, pitch, yaw, axis, prismatic) per joint
    type UrdfJoint = (f64, f64, f64, f64, f64, f64, [f64; 3], bool);
    let joints: [UrdfJoint; 4] = [
        (0.1, 0.2, 0.3, 0.1, 0.2, 0.3, [1., 0., 0.], false),
        (0., 0.4, 0., 0., 0., 0., [0., -1., 0.], false),
        (0.3, 0., 0., -0.5, 0., 1., [1., 1., 1.], true),
        (0., 0., 0.2, 3.1, -0.4, 0., [0., 0., -1.], false),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..200 {
        let q: Vec<f64> = (0..4).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut expected = kinesight_spatial::Pose::identity();
        for ((x, y, z, r, p, yaw, axis, prismatic), qj) in joints.iter().zip(&q) {
            let origin = kinesight_spatial::Pose::from_parts(
                Translation3::new(*x, *y, *z),
                Rotation3::from_euler_angles(*r, *p, *yaw),
            );
            let axis = Unit::new_normalize(Vector3::from(*axis));
            let motion = if *prismatic {
                kinesight_spatial::Pose::from_parts(
                    Translation3::from(axis.into_inner() * *qj),
                    Rotation3::identity(),
                )
            } else {
                kinesight_spatial::Pose::from_parts(
                    Translation3::identity(),
                    Rotation3::from_axis_angle(&axis, *qj),
                )
            };
            expected = expected * origin * motion;
        }
        let t = robot.tool_pose(&q).unwrap();
        assert!((t.to_homogeneous() - expected.to_homogeneous()).abs().max() < 1e-12, "q = {q:?}");
    }
}

#[test]
fn urdf_errors_are_reported() {
    let tree = r#"<robot name="tree"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
      <joint name="j2" type="continuous"><parent link="a"/><child link="c"/><axis xyz="0 0 1"/></joint></robot>"#;
    let e = urdf::from_urdf_str(tree, None, Path::new("tree.urdf")).unwrap_err().to_string();
    assert!(e.contains("tree.urdf") && e.contains("name the tip"), "{e}");
    assert_eq!(urdf::from_urdf_str(tree, Some("c"), Path::new("tree.urdf")).unwrap().dof(), 1);
    let e = urdf::from_urdf_str(tree, Some("zz"), Path::new("tree.urdf")).unwrap_err().to_string();
    assert!(e.contains("zz"), "{e}");
    let floating = tree.replace("type=\"continuous\"", "type=\"floating\"");
    let e = urdf::from_urdf_str(&floating, Some("b"), Path::new("f.urdf")).unwrap_err().to_string();
    assert!(e.contains("Floating"), "{e}");
    let e = urdf::from_urdf_str("<robot", None, Path::new("bad.urdf")).unwrap_err().to_string();
    assert!(e.contains("bad.urdf"), "{e}");
}
