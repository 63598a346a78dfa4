//! Base inertial parameters against the book: Example 1.8 and Table 1.3 (RX-90), the numeric
//! identifiable set D4, the structures of D5 (digest of chapter 1), and the identity
//! IDM(standard) = W_base theta_base.

use kinesight_identify::base_parameters::{
    BaseParameterOptions, BaseParameters, closed_form_grouping, numeric_base_parameters,
    random_states,
};
use kinesight_robot::dynamics::RegressorLayout;
use kinesight_robot::{
    DynamicsOptions, JointDrive, JointType, LinkInertia, MdhParameters, Robot, description,
};
use nalgebra::{DVector, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::FRAC_PI_2;

/// A copy of `robot` with random physically valid inertias, rotor inertias and friction.
fn randomised(robot: &Robot, seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut robot = robot.clone();
    for joint in robot.joints_mut() {
        let m = rng.random_range(0.5..5.0);
        let com = Vector3::from_fn(|_, _| rng.random_range(-0.2..0.2));
        let a = Matrix3::from_fn(|_, _| rng.random_range(-0.1..0.1));
        joint.inertia =
            LinkInertia::from_mass_com(m, com, a * a.transpose() + Matrix3::identity() * 0.01);
        joint.drive = JointDrive::khalil(
            rng.random_range(0.1..0.5),
            rng.random_range(0.1..1.0),
            rng.random_range(0.1..1.0),
        );
    }
    robot
}

fn rx90() -> Robot {
    description::load("rx90").unwrap()
}

fn layout(rotor_inertia: bool, friction: bool) -> RegressorLayout {
    RegressorLayout { rotor_inertia, friction, offset: false }
}

fn numeric(robot: &Robot, layout: RegressorLayout) -> BaseParameters {
    let options = BaseParameterOptions { layout, ..Default::default() };
    let base = numeric_base_parameters(robot, &options).unwrap();
    assert!(
        base.consistent(),
        "greedy rank {} != SVD rank {}",
        base.count(),
        base.selection.svd_rank
    );
    base
}

#[test]
fn rx90_has_the_d4_identifiable_set() {
    let robot = randomised(&rx90(), 1);
    let base = numeric(&robot, RegressorLayout::default());
    assert_eq!(base.count(), 52);
    assert_eq!(base.standard_count(), 78);
    let mut expected: Vec<String> =
        "ZZ1 Fs1 Fv1 XX2 XY2 XZ2 YZ2 ZZ2 MX2 MY2 Fs2 Fv2".split(' ').map(String::from).collect();
    for j in 3..=6 {
        for p in ["XX", "XY", "XZ", "YZ", "ZZ", "MX", "MY", "Ia", "Fs", "Fv"] {
            expected.push(format!("{p}{j}"));
        }
    }
    assert_eq!(base.kept_names(), expected);
    // Table 1.3: 66 standard inertial parameters (with Ia) reduce to 40.
    let inertial = numeric(&robot, layout(true, false));
    assert_eq!((inertial.standard_count(), inertial.count()), (66, 40));
}

#[test]
fn rx90_example_1_8_grouping_relations() {
    let robot = randomised(&rx90(), 2);
    let lay = layout(true, false);
    let base = numeric(&robot, lay);
    let theta = base.base_values_of(&robot).unwrap();
    let names = base.base_names();
    let value = |name: &str| {
        let k = names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("{name} not in {names:?}"));
        theta[k]
    };
    let k: Vec<LinkInertia> = robot.joints().iter().map(|j| j.inertia).collect();
    let ia: Vec<f64> = robot.joints().iter().map(|j| j.drive.ia).collect();
    let (d3, rl4) = (0.45, 0.45);
    let m3456 = k[2].m + k[3].m + k[4].m + k[5].m;
    let m456 = k[3].m + k[4].m + k[5].m;
    let expected = [
        ("ZZR1", k[0].zz + ia[0] + k[1].yy + d3 * d3 * m3456 + k[2].yy),
        ("XXR2", k[1].xx - k[1].yy - d3 * d3 * m3456),
        ("XZR2", k[1].xz - d3 * k[2].mz),
        ("ZZR2", k[1].zz + ia[1] + d3 * d3 * m3456),
        ("MXR2", k[1].mx + d3 * m3456),
        ("XXR3", k[2].xx - k[2].yy + k[3].yy + 2.0 * rl4 * k[3].mz + rl4 * rl4 * m456),
        ("ZZR3", k[2].zz + k[3].yy + 2.0 * rl4 * k[3].mz + rl4 * rl4 * m456),
        ("MYR3", k[2].my + k[3].mz + rl4 * m456),
        ("XXR4", k[3].xx + k[4].yy - k[3].yy),
        ("ZZR4", k[3].zz + k[4].yy),
        ("MYR4", k[3].my - k[4].mz),
        ("XXR5", k[4].xx + k[5].yy - k[4].yy),
        ("ZZR5", k[4].zz + k[5].yy),
        ("MYR5", k[4].my + k[5].mz),
        ("XXR6", k[5].xx - k[5].yy),
        // Not grouped (Table 1.3): standard values.
        ("XY2", k[1].xy),
        ("YZ2", k[1].yz),
        ("MY2", k[1].my),
        ("ZZ6", k[5].zz),
        ("Ia3", ia[2]),
    ];
    for (name, e) in expected {
        let v = value(name);
        assert!((v - e).abs() < 1e-9 * (1.0 + e.abs()), "{name}: numeric {v}, Example 1.8 {e}");
    }
    // Table 1.3's names, in order.
    let table: Vec<&str> = "ZZR1 XXR2 XY2 XZR2 YZ2 ZZR2 MXR2 MY2 \
        XXR3 XY3 XZ3 YZ3 ZZR3 MX3 MYR3 Ia3 XXR4 XY4 XZ4 YZ4 ZZR4 MX4 MYR4 Ia4 \
        XXR5 XY5 XZ5 YZ5 ZZR5 MX5 MYR5 Ia5 XXR6 XY6 XZ6 YZ6 ZZ6 MX6 MY6 Ia6"
        .split_whitespace()
        .collect();
    assert_eq!(names, table);
}

#[test]
fn closed_form_grouping_equals_the_numeric_base_parameters() {
    for seed in 3..6 {
        let robot = randomised(&rx90(), seed);
        let lay = RegressorLayout::default();
        let base = numeric(&robot, lay);
        let chi = lay.parameters(&robot);
        let grouped = closed_form_grouping(&robot, &chi, lay).unwrap();
        assert!(grouped.exact(), "{:?}", grouped.notes);
        assert_eq!(grouped.kept(), base.kept);
        assert_eq!(grouped.base_names(), base.base_names());
        let numeric_values = base.base_values(&chi).unwrap();
        for (k, (a, b)) in grouped.base_values().iter().zip(numeric_values.iter()).enumerate() {
            assert!(
                (a - b).abs() < 1e-9 * (1.0 + b.abs()),
                "{}: closed form {a}, numeric {b}",
                base.base_names()[k]
            );
        }
    }
}

#[test]
fn inverse_dynamics_equals_the_base_regressor_times_the_base_parameters() {
    let robot = randomised(&rx90(), 7);
    let lay = RegressorLayout::default();
    let base = numeric(&robot, lay);
    let theta = base.base_values_of(&robot).unwrap();
    let mut data = robot.dynamics_data();
    let mut w = robot.regressor_matrix(lay);
    for (q, qd, qdd) in random_states(&robot, 25, 2.0, 5.0, 99) {
        let tau = robot
            .inverse_dynamics(&q, &qd, &qdd, None, DynamicsOptions::default(), &mut data)
            .unwrap()
            .clone();
        robot.regressor(&q, &qd, &qdd, lay, &mut data, &mut w).unwrap();
        let w_base = base.select_columns(&w).unwrap();
        let predicted: DVector<f64> = &w_base * &theta;
        let err = (&predicted - &tau).amax();
        assert!(err < 1e-10 * (1.0 + tau.amax()), "IDM {tau} vs W_base theta {predicted}");
    }
    // The grouping matrix maps standard to base parameters.
    let k = base.grouping_matrix();
    let chi = DVector::from_vec(lay.parameters(&robot));
    assert!((&k * chi - &theta).amax() < 1e-12);
    let relations = base.relations();
    println!("{}", relations.join("\n"));
    assert!(
        relations[0].starts_with("ZZR1 = ZZ1 + 1 Ia1 + 1 YY2 + 1 YY3 + 0.2025 M3"),
        "{relations:?}"
    );
}

fn structure(name: &str, rows: &[(JointType, f64, f64, f64, f64)], gravity: [f64; 3]) -> Robot {
    let rows: Vec<(JointType, MdhParameters)> = rows
        .iter()
        .map(|&(t, alpha, d, theta, r)| (t, MdhParameters::new(alpha, d, theta, r)))
        .collect();
    let mut robot = Robot::from_mdh(name, &rows);
    robot.gravity = Vector3::from(gravity);
    randomised(&robot, 11)
}

#[test]
fn d5_structures_have_the_listed_base_parameters() {
    use JointType::{Prismatic as P, Revolute as R};
    let down = [0.0, 0.0, -9.81];
    let sideways = [0.0, -9.81, 0.0];
    let cases: Vec<(&str, Robot, usize, usize, &str)> = vec![
        (
            "planar 3R, vertical axes",
            structure(
                "3R-v",
                &[(R, 0.0, 0.0, 0.0, 0.0), (R, 0.0, 0.5, 0.0, 0.0), (R, 0.0, 0.4, 0.0, 0.0)],
                down,
            ),
            9,
            15,
            "ZZ1 ZZ2 MX2 MY2 Ia2 ZZ3 MX3 MY3 Ia3",
        ),
        (
            "planar 3R, horizontal axes",
            structure(
                "3R-h",
                &[(R, 0.0, 0.0, 0.0, 0.0), (R, 0.0, 0.5, 0.0, 0.0), (R, 0.0, 0.4, 0.0, 0.0)],
                sideways,
            ),
            11,
            17,
            "ZZ1 MX1 MY1 ZZ2 MX2 MY2 Ia2 ZZ3 MX3 MY3 Ia3",
        ),
        (
            "SCARA RRPR",
            structure(
                "scara",
                &[
                    (R, 0.0, 0.0, 0.0, 0.0),
                    (R, 0.0, 0.5, 0.0, 0.0),
                    (P, 0.0, 0.4, 0.0, 0.0),
                    (R, 0.0, 0.0, 0.0, 0.0),
                ],
                down,
            ),
            11,
            19,
            "ZZ1 ZZ2 MX2 MY2 Ia2 M3 Ia3 ZZ4 MX4 MY4 Ia4",
        ),
        (
            "PRR",
            structure(
                "prr",
                &[(P, 0.0, 0.0, 0.0, 0.0), (R, FRAC_PI_2, 0.0, 0.0, 0.0), (R, 0.0, 0.7, 0.0, 0.0)],
                down,
            ),
            9,
            15,
            "M1 Ia1 ZZ2 MX2 MY2 ZZ3 MX3 MY3 Ia3",
        ),
        (
            "RPR",
            structure(
                "rpr",
                &[
                    (R, 0.0, 0.0, 0.0, 0.0),
                    (P, -FRAC_PI_2, 0.0, 0.0, 0.0),
                    (R, FRAC_PI_2, 0.0, 0.0, 0.3),
                ],
                down,
            ),
            9,
            15,
            "ZZ1 MX2 MZ2 M2 Ia2 ZZ3 MX3 MY3 Ia3",
        ),
        (
            "Cartesian PPP",
            structure(
                "ppp",
                &[
                    (P, 0.0, 0.0, 0.0, 0.0),
                    (P, FRAC_PI_2, 0.0, FRAC_PI_2, 0.0),
                    (P, FRAC_PI_2, 0.0, 0.0, 0.0),
                ],
                down,
            ),
            4,
            10,
            "M1 Ia1 M2 M3",
        ),
        (
            "horizontal-P RR",
            structure(
                "prr-h",
                &[(P, FRAC_PI_2, 0.0, 0.0, 0.0), (R, 0.0, 0.0, 0.0, 0.0), (R, 0.0, 0.5, 0.0, 0.0)],
                down,
            ),
            8,
            14,
            "M1 ZZ2 MX2 MY2 ZZ3 MX3 MY3 Ia3",
        ),
        (
            "RRP",
            structure(
                "rrp",
                &[
                    (R, 0.0, 0.0, 0.0, 0.0),
                    (R, FRAC_PI_2, 0.0, 0.0, 0.0),
                    (P, FRAC_PI_2, 0.0, 0.0, 0.0),
                ],
                down,
            ),
            13,
            19,
            "ZZ1 XX2 XY2 XZ2 YZ2 ZZ2 MX2 MY2 MX3 MY3 MZ3 M3 Ia3",
        ),
    ];
    for (name, robot, inertial, with_friction, kept) in cases {
        let base = numeric(&robot, layout(true, false));
        assert_eq!(base.count(), inertial, "{name}: {:?}", base.kept_names());
        assert_eq!(base.kept_names().join(" "), kept, "{name}");
        let all = numeric(&robot, RegressorLayout::default());
        assert_eq!(all.count(), with_friction, "{name}");
        // The book's rules give the same set except for the Cartesian robot (pitfall P7).
        let chi = layout(true, false).parameters(&robot);
        let grouped = closed_form_grouping(&robot, &chi, layout(true, false)).unwrap();
        if name == "Cartesian PPP" {
            assert!(!grouped.exact());
            assert_eq!(grouped.kept().len(), 6, "rule 7 keeps Ia2 and Ia3");
            continue;
        }
        assert_eq!(grouped.kept(), base.kept, "{name}: rules vs numeric");
        assert!(grouped.exact(), "{name}: {:?}", grouped.notes);
        let theta = base.base_values(&chi).unwrap();
        for (a, b) in grouped.base_values().iter().zip(theta.iter()) {
            assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{name}: {a} vs {b}");
        }
    }
}

#[test]
fn closed_form_rejects_bad_input() {
    let robot = rx90();
    let lay = RegressorLayout::default();
    assert!(closed_form_grouping(&robot, &[0.0; 3], lay).is_err());
    let mut chi = lay.parameters(&robot);
    chi[0] = f64::NAN;
    assert!(closed_form_grouping(&robot, &chi, lay).is_err());
    let options = BaseParameterOptions { samples: 2, ..Default::default() };
    assert!(numeric_base_parameters(&robot, &options).is_err());
}
