//! The scenario suite: every TOML file of `scenarios/` (ViSP cases V1-V24 of
//! anchors-visual-servoing.md 1.3) runs and meets its expectations (convergence below its
//! threshold, iteration counts within the tolerance where a reference is given, final poses).

use std::path::PathBuf;

use kinesight_servo::scenario::{Scenario, ScenarioReport};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

fn run(file: &str) -> ScenarioReport {
    let s = Scenario::from_file(&dir().join(file)).unwrap_or_else(|e| panic!("{e}"));
    let r = s.run().unwrap_or_else(|e| panic!("{file}: {e}"));
    eprintln!("{r}");
    assert!(r.passed(), "{file} failed:\n{r}");
    r
}

macro_rules! scenarios {
    ($($test:ident => $file:literal),* $(,)?) => {
        $(
            #[test]
            fn $test() {
                run($file);
            }
        )*
        const FILES: &[&str] = &[$($file),*];
    };
}

scenarios! {
    v01 => "v01_ibvs_4pts.toml",
    v02 => "v02_ibvs_4pts_plotter.toml",
    v02b => "v02b_ibvs_4pts_desired.toml",
    v02c => "v02c_ibvs_4pts_mean.toml",
    v03 => "v03_ibvs_adaptive_gain.toml",
    v04 => "v04_ibvs_continuous_adaptive.toml",
    v05 => "v05_ibvs_json.toml",
    v06 => "v06_ibvs_arm.toml",
    v07 => "v07_point_desired.toml",
    v08 => "v08_point_mean_cve_eje.toml",
    v09 => "v09_point_desired_cve_eje.toml",
    v10 => "v10_four_points_mean.toml",
    v11 => "v11_point3d.toml",
    v12 => "v12_theta_u.toml",
    v13 => "v13_pbvs_cdmc.toml",
    v14 => "v14_pbvs_cmcd.toml",
    v15 => "v15_2half_d_point3d_z.toml",
    v16 => "v16_2half_d_log_depth.toml",
    v17 => "v17_2half_d_translation.toml",
    v18 => "v18_circle.toml",
    v19 => "v19_sphere.toml",
    v19b => "v19b_sphere_secondary.toml",
    v20 => "v20_line.toml",
    v21 => "v21_square_lines.toml",
    v22 => "v22_cylinder.toml",
    v23a => "v23a_polar_pure-z.toml",
    v23b => "v23b_polar_pure-x.toml",
    v23c => "v23c_polar_rz-180.toml",
    v23d => "v23d_polar_rx-45.toml",
    v23e => "v23e_polar_complex.toml",
    v23f => "v23f_polar_problem.toml",
    v24 => "v24_segments.toml",
}

#[test]
fn every_scenario_file_has_a_test() {
    let mut on_disk: Vec<String> = std::fs::read_dir(dir())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = FILES.iter().map(|s| s.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed);
}

/// V13b (`servoSimu3D_cdMc_CamVelocityWithoutVpServo.cpp`): the closed form [6.71]
/// `v = -lambda c_R_c* c*_t_c`, `omega = -lambda theta-u` equals the task of V13 (pseudo-inverse
/// of the current L) to machine precision over the 200 iterations.
#[test]
fn v13b_closed_form_equals_the_task() {
    use kinesight_servo::{FreeFlyingCamera, laws};
    use kinesight_spatial::{Pose, pose_to_vector};
    let s = Scenario::from_file(&dir().join("v13_pbvs_cdmc.toml")).unwrap();
    let r = s.run().unwrap();
    let w_m_o = s.initial.pose();
    let desired = s.desired.pose();
    let mut cam = FreeFlyingCamera::new(Pose::identity());
    for _ in 0..200 {
        let c_m_o = cam.world_from_camera.inverse() * w_m_o;
        let v = laws::pbvs_desired_from_camera(&(desired * c_m_o.inverse()), 1.0).unwrap();
        cam.apply(&v).unwrap();
    }
    let p = pose_to_vector(&(cam.world_from_camera.inverse() * w_m_o));
    for k in 0..6 {
        assert!(
            (p[k] - r.final_pose[k]).abs() < 1e-12,
            "component {k}: {} vs {}",
            p[k],
            r.final_pose[k]
        );
    }
}

/// V14 (cMcd, cRcd) converges to the same pose as V13 (cdMc, cdRc).
#[test]
fn v14_reaches_the_pose_of_v13() {
    let a = run("v13_pbvs_cdmc.toml");
    let b = run("v14_pbvs_cmcd.toml");
    for k in 0..3 {
        assert!((a.final_pose[k] - b.final_pose[k]).abs() < 1e-3);
    }
}

/// A scenario file with an unknown field or a bad value is refused with a message naming it.
#[test]
fn bad_scenario_files_name_the_field() {
    let text = std::fs::read_to_string(dir().join("v02_ibvs_4pts_plotter.toml")).unwrap();
    let e = Scenario::from_toml_str(&text.replace("gain = 0.5", "gian = 0.5"), "x.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.toml") && e.contains("gian"), "{e}");
    let e = Scenario::from_toml_str(
        &text.replace("interaction = \"current\"", "interaction = \"sideways\""),
        "y.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("y.toml") && e.contains("sideways"), "{e}");
    let e = Scenario::from_toml_str(
        &text.replace("max_iterations = 1000", "max_iterations = 0"),
        "z.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("max_iterations"), "{e}");
}
