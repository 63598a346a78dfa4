//! End-to-end tests of the `kinesight` application: the robot commands, readable and JSON,
//! against values from the book and Peter Corke's toolbox, and the errors users see.

use std::process::{Command, Output};

fn kinesight(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_kinesight")).args(args).output().expect("the binary runs")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = kinesight(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn fk_json_gives_the_book_pose() {
    let v = json(&["robot", "fk", "rx90", "--q", "0.1,-0.5,0.8,0.3,0.6,-0.2", "--json"]);
    let p = numbers(&v["position"]);
    let expected = [0.2606195106, 0.0261491731, 0.2141599277];
    for (a, b) in p.iter().zip(expected) {
        assert!((a - b).abs() < 1e-9, "{p:?}");
    }
}

#[test]
fn jacobian_json_gives_det_and_rank() {
    let v = json(&[
        "robot",
        "jacobian",
        "rx90",
        "--q",
        "0.1,-0.5,0.8,0.3,0.6,-0.2",
        "--frame",
        "link:3",
        "--json",
    ]);
    assert!((v["determinant"].as_f64().unwrap() - 0.020865586178478626).abs() < 1e-12);
    assert_eq!(v["rank"].as_u64(), Some(6));
    // q = 0 is a wrist singularity (S5 = 0): rank 5.
    let v = json(&["robot", "jacobian", "rx90", "--q", "0,0,0,0,0,0", "--json"]);
    assert_eq!(v["rank"].as_u64(), Some(5));
}

#[test]
fn dynamics_json_matches_rtb_accel() {
    let v = json(&[
        "robot",
        "dynamics",
        "puma560",
        "--q",
        "0,pi/4,pi,0,pi/4,0",
        "--qd",
        "0.1,0.2,0.8,0.2,0.5,1.0",
        "--tau",
        "1.0,3.2,1.8,0.1,0.7,4.6",
        "--json",
    ]);
    let qdd = numbers(&v["qdd"]);
    let expected = [-7.4102, -9.8432, -10.9694, -4.4314, -0.9881, 21.0228];
    for (a, b) in qdd.iter().zip(expected) {
        assert!((a - b).abs() < 1e-4, "{qdd:?}");
    }
    let g = numbers(&v["gravity_torques"]);
    assert!((g[1] - 31.6399).abs() < 1e-4);
}

#[test]
fn readable_output_names_the_robot() {
    let out = kinesight(&["robot", "info", "panda"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Franka Panda: 7 joints"), "{text}");
    let out = kinesight(&["robot", "fk", "puma560", "--q", "0,90deg,-90deg,0,0,0"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("0.020300, -0.150050, 1.535430"), "{text}");
}

#[test]
fn bad_input_fails_with_a_clear_message() {
    let out = kinesight(&["robot", "fk", "rx90", "--q", "0,0,0"]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("expected 6 joint values, got 3"), "{err}");
    let out = kinesight(&["robot", "info", "no-such-robot"]);
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("unknown robot `no-such-robot`") && err.contains("rx90"), "{err}");
    let out = kinesight(&["robot", "fk", "rx90", "--q", "0,0,zero,0,0,0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8(out.stderr).unwrap().contains("`zero` is not a number"));
}

/// `kinesight detect` on ViSP's AprilTag.png: 12 tags 36h11, with both backends.
#[test]
fn detect_finds_the_twelve_tags() {
    let Some(dir) = kinesight_testkit::testdata("visp-images-apriltag/AprilTag") else { return };
    let image = dir.join("AprilTag.png").display().to_string();
    for backend in ["c", "kornia"] {
        let v = json(&["detect", &image, "--family", "36h11", "--backend", backend, "--json"]);
        let tags = v["images"][0]["tags"].as_array().unwrap();
        assert_eq!(tags.len(), 12, "{backend}");
    }
}

/// `kinesight run --scenario` on ViSP's adaptive-gain IBVS case: 92 iterations as ViSP.
#[test]
fn run_reproduces_the_visp_adaptive_gain_scenario() {
    let scenario =
        concat!(env!("CARGO_MANIFEST_DIR"), "/crates/servo/scenarios/v03_ibvs_adaptive_gain.toml");
    let v = json(&["run", "--scenario", scenario, "--json"]);
    assert_eq!(v["converged"].as_bool(), Some(true), "{v}");
    assert_eq!(v["iterations"].as_u64(), Some(92), "{v}");
}

/// `kinesight plan`: the book's three-joint trapezoidal example, T = 2.233333 s.
#[test]
fn plan_gives_the_book_trapezoid_duration() {
    let v = json(&[
        "plan",
        "--robot",
        "planar3r",
        "--goal",
        "1.2,-0.6,2.0",
        "--profile",
        "trapezoidal",
        "--max-velocity",
        "1,2,1.5",
        "--max-acceleration",
        "5,0.5,3",
        "--json",
    ]);
    assert!((v["duration"].as_f64().unwrap() - 2.233333).abs() < 1e-6, "{v}");
}

/// `kinesight plan --profile time-optimal` on the Puma benchmark path of the trajectory crate
/// (Table 4.5 torque and velocity limits; the acceleration bound never binds): both solvers give
/// toppra 0.6.10's traversal time on the same grid (0.718038434 s, which lowers every grid speed
/// by 1e-8), the profile starts and ends on the waypoints at rest, and it uses its torque and
/// velocity limits fully.
#[test]
fn plan_time_optimal_gives_toppra_s_time_with_both_solvers() {
    let base = [
        "plan",
        "--robot",
        "puma560",
        "--start",
        "0,-0.6,0.4,0,0.5,0",
        "--via",
        "0.9,-0.2,0.2,0.6,0.9,0.7",
        "--via",
        "1.6,0.3,-0.5,1.1,0.2,1.4",
        "--goal",
        "2.2,0.1,-0.9,0.4,-0.6,2.0",
        "--profile",
        "time-optimal",
        "--max-torque",
        "97.6,186.4,89.4,24.2,20.1,21.3",
        "--max-velocity",
        "6.5,6.5,6.5,4.5,4.5,4.5",
        "--max-acceleration",
        "1e6",
        "--rate",
        "1000",
        "--json",
    ];
    for solver in ["socp", "reachability"] {
        let v = json(&[&base[..], &["--topp-solver", solver]].concat());
        let t = v["duration"].as_f64().unwrap();
        assert!((t / 0.718038434 - 1.0).abs() < 1e-7, "{solver}: T = {t}");
        let report = &v["time_optimal"];
        assert_eq!(report["solver"], solver);
        for limit in ["torque_usage", "velocity_usage"] {
            let used = report[limit].as_f64().unwrap();
            assert!(used > 1.0 - 1e-6 && used < 1.0 + 1e-6, "{solver}: {limit} = {used}");
        }
        assert!(report["acceleration_usage"].as_f64().unwrap() < 1e-3, "{report}");
        let samples = v["samples"].as_array().unwrap();
        let (first, last) = (&samples[0], &samples[samples.len() - 1]);
        assert_eq!(last["t"].as_f64(), Some(t));
        for (a, b) in numbers(&first["q"]).iter().zip([0.0, -0.6, 0.4, 0.0, 0.5, 0.0]) {
            assert!((a - b).abs() < 1e-12, "{first}");
        }
        for (a, b) in numbers(&last["q"]).iter().zip([2.2, 0.1, -0.9, 0.4, -0.6, 2.0]) {
            assert!((a - b).abs() < 1e-9, "{last}");
        }
        assert!(numbers(&last["qd"]).iter().all(|v| v.abs() < 1e-9), "{last}");
        // the sampled torques (1 kHz) reach the limits; between grid points, where s'' is
        // constant and the path is not, they may pass them slightly (0.43% measured)
        let limits = [97.6, 186.4, 89.4, 24.2, 20.1, 21.3];
        let worst = samples
            .iter()
            .flat_map(|s| numbers(&s["tau"]).into_iter().zip(limits).map(|(t, l)| t.abs() / l))
            .fold(0.0, f64::max);
        assert!(worst > 0.99 && worst < 1.01, "{solver}: torque / limit up to {worst}");
    }
}

/// The errors of `--profile time-optimal`, each naming what to change.
#[test]
fn plan_time_optimal_refuses_bad_input_by_name() {
    let goal = ["plan", "--robot", "puma560", "--goal", "2.2,0.1,-0.9,0.4,-0.6,2"];
    let cases: [(&[&str], &str); 4] = [
        (&["--profile", "time-optimal"], "needs --max-torque"),
        (&["--via", "1,0,0,0,0,0"], "belong to --profile time-optimal"),
        (&["--profile", "time-optimal", "--max-torque", "100", "--via", "1,x,0,0,0,0"], "--via 1"),
        // the gravity torque of the shoulder at the start is 37.5 N m
        (&["--profile", "time-optimal", "--max-torque", "10"], "grid index 0"),
    ];
    for (args, expected) in cases {
        let out = kinesight(&[&goal[..], args].concat());
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}

/// `kinesight plan --rrd`: the robot and its joints at every sample, in a recording rerun
/// verifies.
#[test]
fn plan_streams_the_robot_to_rerun() {
    let dir = std::env::temp_dir().join(format!("kinesight-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rrd = dir.join("plan.rrd").to_string_lossy().into_owned();
    let v = json(&[
        "plan",
        "--robot",
        "rx90",
        "--goal",
        "0.5,-0.3,1.0,0,0.8,0",
        "--json",
        "--rrd",
        &rrd,
    ]);
    let samples = v["samples"].as_array().unwrap().len();
    rerun_rrd(&["verify", &rrd]);
    let printed = rerun_rrd(&["print", &rrd]);
    for entity in
        ["/world/robot/link_6", "/world/tool_path", "/plots/joints/qdd", "/plots/joints/tau"]
    {
        assert!(printed.contains(entity), "{entity} not in the recording:\n{printed}");
    }
    assert!(samples > 10, "{samples}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_converges_on_the_default_scenario() {
    let v = json(&["run", "--json", "--no-rrd"]);
    assert_eq!(v["report"]["stop"]["kind"], "converged");
    assert!(v["report"]["final_image_error_px"].as_f64().unwrap() < 0.5);
    assert!(v["report"]["final_translation_error"].as_f64().unwrap() < 1e-3);
    assert!(v["report"]["final_rotation_error_deg"].as_f64().unwrap() < 0.1);
    assert!(v["latency"]["frame_to_command"]["p99"].as_f64().unwrap() > 0.0);
    assert!(v["report"].get("frames").is_none(), "frames only with --frames");
}

#[test]
fn run_refuses_a_bad_scenario_field_by_name() {
    let dir = std::env::temp_dir().join(format!("kinesight-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/scenarios/ibvs-apriltag.toml"),
    )
    .unwrap()
    .replace("feature_error_px = 0.05", "feature_error_px = -1");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = kinesight(&["run", "--scenario", path.to_str().unwrap(), "--no-rrd"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("stop.feature_error_px") && err.contains("bad.toml"), "{err}");
}

#[test]
fn run_records_a_dataset_that_replays() {
    let dir = std::env::temp_dir().join(format!("kinesight-rec-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = kinesight(&[
        "run",
        "--scenario",
        "pbvs-apriltag",
        "--record",
        dir.to_str().unwrap(),
        "--no-rrd",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = kinesight(&["replay", dir.to_str().unwrap(), "--tag-size", "0.1", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let summary: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(summary["detection_rate"].as_f64(), Some(1.0), "{summary}");

    // the same frames as a video file (MJPEG), replayed with the dataset's camera file
    let dataset = kinesight_dataset::Dataset::open(&dir).unwrap();
    let video = dir.join("run.avi");
    let cam = dataset.camera();
    let mut writer =
        kinesight_vision::VideoWriter::mjpeg(&video, cam.width as usize, cam.height as usize, 25.0)
            .unwrap();
    for k in 0..dataset.len() {
        writer.write(&dataset.load_frame(k).unwrap()).unwrap();
    }
    writer.finish().unwrap();
    let video = video.to_str().unwrap();
    let out = kinesight(&["replay", video, "--tag-size", "0.1", "--json"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no camera model") && err.contains("--camera"), "{err}");
    let camera = dir.join("camera.yaml");
    let camera = camera.to_str().unwrap();
    let out = kinesight(&["replay", video, "--camera", camera, "--tag-size", "0.1", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let summary: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(summary["processed"].as_u64(), Some(dataset.len() as u64), "{summary}");
    assert_eq!(summary["detection_rate"].as_f64(), Some(1.0), "{summary}");

    // a camera device that is not there: a clear error, naming it
    let out = kinesight(&["capture", "--camera", "89", "--intrinsics", camera, "--frames", "1"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/dev/video89"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn calibrate_reproduces_the_opencv_sample_camera() {
    let Some(dir) = kinesight_testkit::testdata("opencv-samples-calib") else { return };
    let pattern = format!("{}/left*.jpg", dir.display());
    let v =
        json(&["calibrate", "--images", &pattern, "--board", "9x6", "--square", "0.025", "--json"]);
    let fx = v["fx"].as_f64().unwrap();
    assert!((fx / 535.916 - 1.0).abs() < 0.005, "{v}");
    assert!(v["rms"].as_f64().unwrap() <= 0.45, "{v}");
}

/// The rerun executable of the README's test command (`cargo xtask test` sets KINESIGHT_RERUN;
/// the venv `cargo xtask install` makes is the fallback).
fn rerun() -> std::path::PathBuf {
    std::env::var_os("KINESIGHT_RERUN")
        .map(std::path::PathBuf::from)
        .or_else(|| {
            let venv = std::path::Path::new(&std::env::var_os("HOME")?)
                .join(".cache/kinesight/rerun-venv/bin/rerun");
            venv.is_file().then_some(venv)
        })
        .expect("no rerun CLI: run `cargo xtask install` or set KINESIGHT_RERUN")
}

fn rerun_rrd<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> String {
    let out = Command::new(rerun()).arg("rrd").args(args).output().expect("the rerun CLI runs");
    let shown: Vec<_> = args.iter().map(|a| a.as_ref().to_string_lossy()).collect();
    assert!(out.status.success(), "rerun rrd {shown:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Rows of `entity`'s chunks that hold `column`, from `rerun rrd print`'s chunk lines
/// (`Chunk(ID) with N rows (SIZE) - /ENTITY - data columns: [...]`).
fn rows(printed: &str, entity: &str, column: &str) -> u64 {
    printed
        .lines()
        .filter_map(|line| {
            let rest = line.strip_prefix("Chunk(")?;
            let (_, rest) = rest.split_once(") with ")?;
            let (n, rest) = rest.split_once(" rows")?;
            let (_, rest) = rest.split_once(" - ")?;
            let (path, columns) = rest.split_once(" - data columns: ")?;
            (path == entity && columns.contains(column)).then(|| n.parse::<u64>().ok())?
        })
        .sum()
}

/// `kinesight run --rrd`: the recording verifies with rerun's own CLI (the same version as the
/// SDK), holds the documented entity tree with one entry per frame, and two lock-step runs hold
/// the same data once the wall-clock `latency/` series are dropped.
#[test]
fn run_streams_a_recording_rerun_verifies_and_reproduces() {
    let dir = std::env::temp_dir().join(format!("kinesight-rrd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let mut frames = 0;
    for name in ["a.rrd", "b.rrd"] {
        let v = json(&["run", "--json", "--rrd", &path(name)]);
        frames = v["report"]["iterations"].as_u64().unwrap();
    }
    rerun_rrd(&["verify", &path("a.rrd")]);
    let printed = rerun_rrd(&["print", &path("a.rrd")]);
    // one entry per frame: the rows of the chunks holding each entity's per-frame data
    for (entity, column) in [
        ("/world/camera/image", "Image:buffer"),
        ("/world/camera/image/detected", "Points2D:positions"),
        ("/world/robot/link_1", "Transform3D:translation"),
        ("/plots/error_norm", "Scalars:scalars"),
        ("/plots/joints/q", "Scalars:scalars"),
    ] {
        assert_eq!(rows(&printed, entity, column), frames, "{entity} {column}");
    }
    for entity in [
        "/world/camera/image",
        "/world/camera/image/detected",
        "/world/camera/image/desired",
        "/world/robot/link_6",
        "/world/robot/skeleton",
        "/world/target",
        "/plots/error_norm",
        "/plots/joints/q",
        "/latency/frame_to_command",
        "/events",
    ] {
        assert!(printed.contains(entity), "{entity} not in the recording:\n{printed}");
    }
    // the SDK batches rows into chunks on the wall clock: re-chunk both files the same way
    // (one chunk per entity) and compare the data, not its order
    let compact = |from: &str, to: &str| {
        rerun_rrd(&["optimize", "--max-rows", "1000000", "--max-size", "1GiB", from, "-o", to]);
    };
    let compare = |a: &str, b: &str| {
        let out = Command::new(rerun())
            .args(["rrd", "compare", "--unordered", a, b])
            .output()
            .expect("the rerun CLI runs");
        out.status.success()
    };
    for name in ["a", "b"] {
        let mut args = vec!["filter".to_string()];
        for entity in kinesight_pipeline::viz::paths::LATENCY {
            args.extend(["--drop-entity".into(), entity.into()]);
        }
        args.extend(["-o".into(), path(&format!("{name}-sim.rrd")), path(&format!("{name}.rrd"))]);
        rerun_rrd(&args);
        compact(&path(&format!("{name}-sim.rrd")), &path(&format!("{name}-sim-compact.rrd")));
        compact(&path(&format!("{name}.rrd")), &path(&format!("{name}-compact.rrd")));
    }
    assert!(
        compare(&path("a-sim-compact.rrd"), &path("b-sim-compact.rrd")),
        "two lock-step runs logged different data outside latency/"
    );
    // the comparison sees differences: the wall-clock latencies differ from run to run
    assert!(!compare(&path("a-compact.rrd"), &path("b-compact.rrd")));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `kinesight press`: the vision-then-force scenario completes, holds 10 +- 0.5 N while sliding
/// with a bounded peak at the switch, and its recording shows the forces, the tip and the
/// phase changes.
#[test]
fn press_holds_the_force_and_records_it() {
    let dir = std::env::temp_dir().join(format!("kinesight-press-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rrd = dir.join("press.rrd").to_string_lossy().into_owned();
    let v = json(&["press", "--json", "--rrd", &rrd]);
    assert_eq!(v["outcome"]["kind"], "completed", "{v}");
    assert!(v["peak_force_at_switch"].as_f64().unwrap() <= 15.0, "{v}");
    assert!(v["slide_force_error"].as_f64().unwrap() <= 0.5, "{v}");
    assert!(v.get("records").is_none(), "records only with --records");
    rerun_rrd(&["verify", &rrd]);
    let printed = rerun_rrd(&["print", &rrd]);
    for entity in [
        "/plots/force/true",
        "/plots/force/measured",
        "/plots/force/reference",
        "/plots/tip/clearance_mm",
        "/plots/vision/image_error_px",
        "/world/tip_path",
        "/events",
    ] {
        assert!(printed.contains(entity), "{entity} not in the recording:\n{printed}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `kinesight run --connect URL`: the run streams to a running rerun server (here `rerun --save`,
/// which writes what it receives to a file, headless), which receives every frame.
#[test]
fn run_streams_to_a_running_viewer() {
    let dir = std::env::temp_dir().join(format!("kinesight-connect-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let saved = dir.join("received.rrd");
    // a free port: bind port 0, note it, let it go
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let mut server = Command::new(rerun());
    server
        .args(["--port", &port.to_string(), "--save"])
        .arg(&saved)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
    // SIGINT stops the server, sent to its own process group: the Python launcher of the rerun
    // CLI and the server it runs both get it, as from a terminal's Ctrl-C. A command started in
    // the background by a shell inherits SIGINT ignored, which Python keeps: restore the default.
    std::os::unix::process::CommandExt::process_group(&mut server, 0);
    // SAFETY: signal() is async-signal-safe; the closure touches nothing else.
    unsafe {
        std::os::unix::process::CommandExt::pre_exec(&mut server, || {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        });
    }
    let mut server = server.spawn().expect("rerun --save starts");
    let listening = (0..100).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(100));
        std::net::TcpStream::connect(("127.0.0.1", port)).is_ok()
    });
    assert!(listening, "rerun --save did not listen on port {port}");
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let v = json(&["run", "--json", "--no-rrd", "--connect", &url]);
    let frames = v["report"]["iterations"].as_u64().unwrap();
    // rerun stops saving on Ctrl-C (SIGINT), closing the file
    let group = format!("-{}", server.id());
    let _ = Command::new("kill").args(["-INT", "--", &group]).status();
    let stopped = (0..300).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(100));
        server.try_wait().is_ok_and(|status| status.is_some())
    });
    if !stopped {
        let _ = server.kill();
        let _ = server.wait();
        panic!("rerun --save did not stop within 30 s of SIGINT");
    }
    let printed = rerun_rrd(&["print", saved.to_str().unwrap()]);
    assert_eq!(rows(&printed, "/world/camera/image", "Image:buffer"), frames, "{printed}");
    assert_eq!(rows(&printed, "/plots/error_norm", "Scalars:scalars"), frames);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped recording of the default scenario (datasets/ibvs-apriltag) replays through the
/// loop on a fresh clone: every frame gives a command, and the recorded run's convergence
/// comes back at its last frame.
#[test]
fn run_replays_the_shipped_recording() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/ibvs-apriltag");
    let v = json(&["run", "--source", dir, "--no-rrd", "--json", "--frames"]);
    let report = &v["report"];
    assert_eq!(report["stop"]["kind"], "converged", "{report}");
    assert_eq!(report["iterations"], 154);
    let frames = report["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 154);
    for f in frames {
        assert_eq!(f["qd_command"].as_array().unwrap().len(), 6);
    }
    assert!(report["final_image_error_px"].as_f64().unwrap() < 0.05);
    // the recorder kept the commands that were sent: the replay computes the same ones
    assert_eq!(v["recorded_commands"]["frames"], 154);
    assert_eq!(v["recorded_commands"]["max_difference"], 0.0);
}
