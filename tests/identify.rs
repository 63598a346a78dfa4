//! End-to-end test of `kinesight identify`: a planar 3R arm in a vertical plane with known
//! inertial and friction parameters moves along a Fourier trajectory; its positions and torques
//! (computed by the inverse dynamic model) are written to a CSV log; the binary must recover the
//! base parameters.

use std::path::PathBuf;
use std::process::Command;

use kinesight::identify::base_parameters::{BaseParameterOptions, numeric_base_parameters};
use kinesight::identify::identification::{FourierTrajectory, simulate};
use kinesight::robot::{DynamicsOptions, description};

const ROBOT: &str = r#"
name = "planar 3R, vertical plane"
convention = "khalil"
gravity = [0, -9.81, 0]

[[joints]]
sigma = 0
alpha = 0
d = 0
theta = 0
r = 0
[joints.inertia]
mass = 3.0
com = [0.25, 0.02, 0.0]
inertia_com = [0.01, 0.06, 0.065, 0.001, 0.0, 0.0]
[joints.drive]
ia = 0.2
fs = 0.8
fv = 0.5

[[joints]]
sigma = 0
alpha = 0
d = 0.5
theta = 0
r = 0
[joints.inertia]
mass = 2.0
com = [0.2, -0.01, 0.0]
inertia_com = [0.005, 0.03, 0.032, 0.0, 0.0, 0.0]
[joints.drive]
ia = 0.1
fs = 0.5
fv = 0.3

[[joints]]
sigma = 0
alpha = 0
d = 0.4
theta = 0
r = 0
[joints.inertia]
mass = 1.0
com = [0.1, 0.01, 0.0]
inertia_com = [0.002, 0.01, 0.011, 0.0, 0.0, 0.0]
[joints.drive]
ia = 0.05
fs = 0.3
fv = 0.2
"#;

fn temp_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kinesight-identify-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn identify_recovers_the_base_parameters_from_a_csv_log() {
    let dir = temp_dir();
    let robot_path = dir.join("planar3r.toml");
    std::fs::write(&robot_path, ROBOT).unwrap();
    let robot = description::load(robot_path.to_str().unwrap()).unwrap();
    let trajectory = FourierTrajectory::new(
        2.0 * std::f64::consts::PI / 10.0,
        vec![0.3, -0.5, 0.4],
        vec![vec![0.4, -0.2, 0.15], vec![-0.3, 0.35, 0.1], vec![0.5, 0.2, -0.25]],
        vec![vec![-0.2, 0.3, 0.1], vec![0.25, -0.15, 0.2], vec![-0.1, 0.4, 0.2]],
    )
    .unwrap();
    let samples = simulate(&robot, &trajectory, 200.0, 20.0, DynamicsOptions::default()).unwrap();
    let mut csv = String::from("# simulated planar 3R\nt,q1,q2,q3,tau1,tau2,tau3\n");
    for k in 0..samples.len() {
        csv.push_str(&format!("{}", samples.time[k]));
        for j in 0..3 {
            csv.push_str(&format!(",{}", samples.q[(k, j)]));
        }
        for j in 0..3 {
            csv.push_str(&format!(",{}", samples.tau[(k, j)]));
        }
        csv.push('\n');
    }
    let log_path = dir.join("log.csv");
    std::fs::write(&log_path, csv).unwrap();
    let out_path = dir.join("residuals.csv");
    let output = Command::new(env!("CARGO_BIN_EXE_kinesight"))
        .args([
            "identify",
            "--robot",
            robot_path.to_str().unwrap(),
            "--log",
            log_path.to_str().unwrap(),
        ])
        .args(["--out", out_path.to_str().unwrap(), "--cutoff", "20", "--consistent", "--json"])
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("identify: regressor 100 %"), "progress on stderr: {stderr}");
    let v: serde_json::Value = serde_json::from_slice(&output.stdout).expect("JSON on stdout");

    // The truth, by the library.
    let base = numeric_base_parameters(&robot, &BaseParameterOptions::default()).unwrap();
    let truth = base.base_values_of(&robot).unwrap();
    let names = base.base_names();
    assert_eq!(names.len(), 17, "planar 3R in a vertical plane: 11 + 6 friction");
    let parameters = v["parameters"].as_array().unwrap();
    assert_eq!(parameters.len(), 17);
    for (p, (name, t)) in parameters.iter().zip(names.iter().zip(truth.iter())) {
        assert_eq!(p["name"].as_str().unwrap(), name);
        let value = p["value"].as_f64().unwrap();
        // Differentiating sampled positions leaves a small error.
        assert!((value - t).abs() < 2e-3 * t.abs().max(0.1), "{name}: {value} vs {t}");
        assert_eq!(p["poorly_identified"].as_bool(), Some(false), "{name}");
    }
    for r in v["rms"]["held_out"].as_array().unwrap() {
        assert!(r.as_f64().unwrap() < 0.02, "{}", v["rms"]);
    }
    let consistent = &v["consistent"];
    assert!(consistent["masses"].as_array().unwrap().iter().all(|m| m.as_f64().unwrap() > 0.0));
    assert!(
        consistent["min_pseudo_inertia_eigenvalues"]
            .as_array()
            .unwrap()
            .iter()
            .all(|e| e.as_f64().unwrap() > 0.0)
    );
    let residuals = std::fs::read_to_string(&out_path).unwrap();
    let mut lines = residuals.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,tau_measured_1,tau_predicted_1,tau_measured_2,tau_predicted_2,tau_measured_3,tau_predicted_3"
    );
    assert!(lines.count() > 3000);

    // The readable table flags nothing here, and bad input is an error, not a panic.
    let table = Command::new(env!("CARGO_BIN_EXE_kinesight"))
        .args([
            "identify",
            "--robot",
            robot_path.to_str().unwrap(),
            "--log",
            log_path.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(table.status.success() && text.contains("ZZR1") && text.contains("%sigma"), "{text}");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "t,q1,q2,q3,tau1,tau2,tau3\n0,0,0,0,0,0,x\n").unwrap();
    let failed = Command::new(env!("CARGO_BIN_EXE_kinesight"))
        .args(["identify", "--robot", robot_path.to_str().unwrap(), "--log", bad.to_str().unwrap()])
        .output()
        .unwrap();
    let message = String::from_utf8_lossy(&failed.stderr);
    assert!(!failed.status.success() && message.contains("bad.csv:2"), "{message}");
    std::fs::remove_dir_all(&dir).ok();
}
