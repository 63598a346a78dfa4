//! The simulator builds without image processing: neither OpenCV nor the AprilTag C library is
//! in its dependency tree (its tests' included), so changing the plant or the renderer does not
//! build them. (Perception lives in kinesight-vision, the loop in kinesight-pipeline.)

use std::process::Command;

#[test]
fn the_simulator_depends_on_neither_opencv_nor_the_apriltag_library() {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["tree", "--quiet", "--offline", "--package", "kinesight-sim"])
        .args(["--edges", "normal,build,dev", "--prefix", "none", "--format", "{p}"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let tree = String::from_utf8(out.stdout).unwrap();
    assert!(tree.lines().any(|l| l.starts_with("kinesight-stage ")), "{tree}");
    for heavy in ["opencv", "opencv-sys", "apriltag-sys", "kinesight-vision"] {
        let found: Vec<&str> =
            tree.lines().filter(|l| l.starts_with(&format!("{heavy} "))).collect();
        assert!(found.is_empty(), "kinesight-sim depends on {found:?}");
    }
}
