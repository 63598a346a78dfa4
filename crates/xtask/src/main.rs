//! Set-up and developer commands, run as `cargo xtask <command>` (alias in .cargo/config.toml).
//!
//! * `cargo xtask run [-- ARGS]`: installs what the application needs, builds it in release mode
//!   and runs `kinesight ARGS` (without ARGS: the main job, a demonstration on the shipped robots).
//! * `cargo xtask test [--no-lint] [--timings]`: installs what the tests need, checks formatting
//!   and the crates' layering, builds every target once while clippy lints it, runs every test
//!   and the doc tests, then prints each phase's time (BUILD.md has the measured figures).
//! * `cargo xtask layers`: the layering check alone (heavy dependencies only where allowed).
//! * `cargo xtask bench`: runs the criterion benches and the peer (Pinocchio) timings.
//!
//! Only missing pieces are installed: Debian packages through apt-get (as root, or through sudo),
//! after checking them with dpkg-query; the rerun viewer and CLI (`pip install
//! rerun-sdk==0.36.3`, the version kinesight-viz's SDK speaks) into a venv under
//! `~/.cache/kinesight/rerun-venv` when its `rerun --version` is not that version. `run`, `test`
//! and `bench` give their commands `KINESIGHT_RERUN` (that executable) and the venv's `bin` first
//! on `PATH`, for the rrd tests and `kinesight run --spawn`. This crate has no dependencies so
//! that it builds in seconds.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

/// Debian packages the workspace's crates need to build or run: OpenBLAS for clarabel's
/// semidefinite cones (kinesight-identify's physically consistent identification); OpenCV 4.6 with
/// clang and libclang for kinesight-vision's `opencv` feature (its bindings are generated with
/// libclang at build time). A C compiler and the Rust toolchain are assumed (cargo itself runs
/// this).
const APT_PACKAGES: &[&str] = &[
    "libopenblas-dev",
    "libopencv-dev",
    "clang",
    "libclang-dev",
    // GStreamer's base plugins (videotestsrc, appsink, videoconvert): the live-camera path of
    // the loop is tested through OpenCV's GStreamer backend without hardware
    "gstreamer1.0-plugins-base",
];

/// The rerun viewer/CLI version: the one kinesight-viz's SDK (`rerun = "=0.36.3"`) speaks (keep
/// in step with `kinesight_viz::RERUN_VERSION`).
const RERUN_VERSION: &str = "0.36.3";
/// The venv rerun-sdk goes in, under the home directory (`kinesight_viz::VENV_DIR`).
const RERUN_VENV: &str = ".cache/kinesight/rerun-venv";
/// The variable naming the rerun executable for the tests and `kinesight run --spawn`
/// (`kinesight_viz::RERUN_ENV`).
const RERUN_ENV: &str = "KINESIGHT_RERUN";

/// The main job: what `cargo xtask run` runs when no arguments are given.
const MAIN_JOB: &[&[&str]] = &[
    // the default closed-loop scenario: IBVS on a rendered AprilTag, Puma 560, computed torque
    &["run"],
    &["robot", "info", "rx90"],
    &["robot", "fk", "rx90", "--q", "0.1,-0.5,0.8,0.3,0.6,-0.2"],
    &["robot", "jacobian", "rx90", "--q", "0.1,-0.5,0.8,0.3,0.6,-0.2", "--frame", "link:3"],
    &["robot", "ik", "rx90", "--target", "0.2606195106,0.0261491731,0.2141599277,0.05,0.9,0.17"],
    &["robot", "ik", "panda", "--target", "0.45,0.16,0.97,1.2,1.6,0.5", "--method", "numeric"],
    &[
        "robot",
        "dynamics",
        "puma560",
        "--q",
        "0,pi/4,pi,0,pi/4,0",
        "--qd",
        "0.1,0.2,0.8,0.2,0.5,1.0",
        "--tau",
        "1.0,3.2,1.8,0.1,0.7,4.6",
    ],
    &["run", "--scenario", "crates/servo/scenarios/v03_ibvs_adaptive_gain.toml"],
    &["plan", "--robot", "rx90", "--goal", "0.5,-0.3,0.4,0.2,0.1,0.6", "--profile", "jerk-limited"],
];

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("run") => run(&args[1..]),
        Some("test") => test(&args[1..]),
        Some("bench") => bench(&args[1..]),
        Some("install") => install().map(|rerun| println!("rerun: {}", rerun.display())),
        Some("layers") => check_layers(),
        _ => {
            eprintln!(
                "usage: cargo xtask <command>\n\
                 \n  run [-- ARGS]   build in release mode and run `kinesight ARGS` (default: the main job)\
                 \n  test [--no-lint] [--timings]\
                 \n                  check formatting, layering and lints, run every test (--timings:\
                 \n                  cargo's build report in target/cargo-timings)\
                 \n  layers          check that heavy dependencies stay in the crates that need them\
                 \n  bench [ARGS]    run the criterion benches (ARGS go to criterion) and the peer timings\
                 \n  install         install the system packages and the rerun viewer/CLI the workspace needs"
            );
            Err("unknown or missing command".into())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

type Result<T = ()> = std::result::Result<T, String>;

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn status(mut command: Command) -> Result {
    eprintln!("xtask: running {command:?}");
    let status = command.status().map_err(|e| format!("cannot start {command:?}: {e}"))?;
    if status.success() { Ok(()) } else { Err(format!("{command:?} failed with {status}")) }
}

/// Installs what is missing; returns the rerun executable.
fn install() -> Result<PathBuf> {
    install_apt(APT_PACKAGES)?;
    install_rerun()
}

fn install_apt(packages: &[&str]) -> Result {
    let missing: Vec<&str> = packages.iter().copied().filter(|p| !apt_installed(p)).collect();
    if missing.is_empty() {
        eprintln!("xtask: system packages: nothing to install");
        return Ok(());
    }
    eprintln!("xtask: installing missing Debian packages: {}", missing.join(" "));
    let root = Command::new("id").arg("-u").output().is_ok_and(|o| o.stdout.starts_with(b"0"));
    let apt = |args: &[&str]| {
        let mut c = if root { Command::new("apt-get") } else { Command::new("sudo") };
        if !root {
            c.arg("apt-get");
        }
        c.args(args).env("DEBIAN_FRONTEND", "noninteractive");
        c
    };
    let started = Instant::now();
    status(apt(&["update", "-qq"]))?;
    let mut install = apt(&["install", "-y", "-qq", "--no-install-recommends"]);
    install.args(&missing);
    status(install)?;
    eprintln!(
        "xtask: installed {} Debian packages (and their dependencies) in {:.0} s",
        missing.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The venv's rerun, installed (`python3 -m venv`, then `pip install rerun-sdk==VERSION`) when
/// it is missing or another version. The wheel is large (about 700 MiB installed); the time it
/// took is printed.
fn install_rerun() -> Result<PathBuf> {
    let home = std::env::var_os("HOME").ok_or("HOME is not set: cannot place the rerun venv")?;
    let venv = Path::new(&home).join(RERUN_VENV);
    let rerun = venv.join("bin").join("rerun");
    let version = |rerun: &Path| {
        Command::new(rerun)
            .arg("--version")
            .output()
            .ok()
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
            .filter(|v| v.split_whitespace().nth(1) == Some(RERUN_VERSION))
    };
    if version(&rerun).is_some() {
        eprintln!("xtask: rerun {RERUN_VERSION}: {}", rerun.display());
        return Ok(rerun);
    }
    let started = Instant::now();
    let python = venv.join("bin").join("python");
    if !python.is_file() {
        let mut make = Command::new("python3");
        make.args(["-m", "venv"]).arg(&venv);
        if status(make).is_err() {
            // Debian's python3 needs its venv module packaged separately
            install_apt(&["python3-venv"])?;
            let mut make = Command::new("python3");
            make.args(["-m", "venv", "--clear"]).arg(&venv);
            status(make)?;
        }
    }
    let mut pip = Command::new(&python);
    pip.args(["-m", "pip", "install", "--quiet", &format!("rerun-sdk=={RERUN_VERSION}")]);
    status(pip)?;
    let found = version(&rerun)
        .ok_or_else(|| format!("{} does not report version {RERUN_VERSION}", rerun.display()))?;
    eprintln!(
        "xtask: installed rerun-sdk {RERUN_VERSION} in {:.0} s: {}",
        started.elapsed().as_secs_f64(),
        found.trim()
    );
    Ok(rerun)
}

/// Gives a command the rerun executable: `KINESIGHT_RERUN` and its folder first on `PATH`.
fn with_rerun<'c>(command: &'c mut Command, rerun: &Path) -> &'c mut Command {
    command.env(RERUN_ENV, rerun);
    if let Some(bin) = rerun.parent() {
        let path = std::env::var_os("PATH").unwrap_or_default();
        let paths = std::iter::once(bin.to_path_buf()).chain(std::env::split_paths(&path));
        if let Ok(joined) = std::env::join_paths(paths) {
            command.env("PATH", joined);
        }
    }
    command
}

fn apt_installed(package: &str) -> bool {
    Command::new("dpkg-query")
        .args(["-W", "-f=${Status}", package])
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("install ok installed"))
}

fn run(args: &[String]) -> Result {
    let rerun = install()?;
    let mut build = cargo();
    build.args(["build", "--release", "--package", "kinesight"]);
    status(build)?;
    let target = std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into());
    let binary = std::path::Path::new(&target).join("release").join("kinesight");
    let args: Vec<String> = args.iter().skip_while(|a| *a == "--").cloned().collect();
    if !args.is_empty() {
        let mut c = Command::new(&binary);
        with_rerun(c.args(&args), &rerun);
        return status(c);
    }
    for job in MAIN_JOB {
        println!("\n$ kinesight {}", job.join(" "));
        let mut c = Command::new(&binary);
        with_rerun(c.args(*job), &rerun);
        status(c)?;
    }
    Ok(())
}

/// The phases of a command with their wall times, printed at the end (also after a failure), so
/// every CI log says where the time went.
#[derive(Default)]
struct Phases {
    done: Vec<(&'static str, f64, bool)>,
    started: Option<Instant>,
}

impl Phases {
    fn run<T>(&mut self, name: &'static str, f: impl FnOnce() -> Result<T>) -> Result<T> {
        let started = Instant::now();
        self.started.get_or_insert(started);
        let result = f();
        self.done.push((name, started.elapsed().as_secs_f64(), result.is_ok()));
        result
    }

    fn print(&self) {
        eprintln!("\nxtask: phase times");
        for (name, seconds, ok) in &self.done {
            let mark = if *ok { "" } else { "  (failed)" };
            eprintln!("xtask:   {name:<16} {:>8.1} s{mark}", seconds);
        }
        if let Some(started) = self.started {
            eprintln!("xtask:   {:<16} {:>8.1} s", "total", started.elapsed().as_secs_f64());
        }
    }
}

fn test(args: &[String]) -> Result {
    let lint = !args.iter().any(|a| a == "--no-lint");
    let timings = args.iter().any(|a| a == "--timings");
    let mut phases = Phases::default();
    let result = test_phases(&mut phases, lint, timings);
    phases.print();
    result
}

/// `cargo xtask test`: install, format check, layering check, one build that also lints, the
/// tests, the documentation examples.
///
/// Clippy runs inside the test build rather than as its own `cargo clippy`: `cargo clippy` checks
/// every dependency in check mode (metadata only), a second pass over the whole tree that the test
/// build cannot reuse. Here clippy-driver compiles the workspace's own crates (lints, then code, as
/// `cargo clippy` does with `RUSTC_WORKSPACE_WRAPPER`) while the dependencies are compiled once,
/// by rustc. Every target is built and linted: libraries, binaries, tests, examples and the
/// criterion benches, which then run once in test mode so that they cannot rot.
fn test_phases(phases: &mut Phases, lint: bool, timings: bool) -> Result {
    let rerun = phases.run("install", install)?;
    if lint {
        phases.run("fmt", || {
            let mut fmt = cargo();
            fmt.args(["fmt", "--all", "--check"]);
            status(fmt)
        })?;
    }
    phases.run("layering", check_layers)?;
    let build_name = if lint { "build + clippy" } else { "build" };
    let mut build_args = vec!["--workspace", "--all-targets", "--no-run"];
    if timings {
        build_args.push("--timings");
    }
    phases.run(build_name, || cargo_test(&build_args, lint, None))?;
    // the same units as the build, the wrapper included (it is part of the workspace crates'
    // fingerprint): nothing is rebuilt
    // every test binary runs even when one fails, so a CI log lists every failure
    let test_args = ["--workspace", "--all-targets", "--no-fail-fast"];
    phases.run("tests", || cargo_test(&test_args, lint, Some(&rerun)))?;
    phases.run("doc tests", || cargo_test(&["--workspace", "--doc"], lint, Some(&rerun)))
}

/// `cargo test ARGS`, linted through clippy-driver when `lint`, with the CI settings and, when
/// given, the rerun executable.
fn cargo_test(args: &[&str], lint: bool, rerun: Option<&Path>) -> Result {
    let mut command = cargo();
    command.arg("test").args(args);
    if lint {
        with_clippy(&mut command)?;
    }
    ci_env(&mut command);
    if let Some(rerun) = rerun {
        with_rerun(&mut command, rerun);
    }
    status(command)
}

/// Under CI (`CI` set), no incremental compilation: a fresh clone rebuilds the workspace's crates
/// anyway (their paths changed), and the incremental caches only cost time and disk there.
fn ci_env(command: &mut Command) -> &mut Command {
    if std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "false" && v != "0") {
        command.env("CARGO_INCREMENTAL", "0");
    }
    command
}

/// Makes a cargo build lint the workspace's crates as `cargo clippy -- -D warnings` would:
/// clippy-driver (from the toolchain that runs this) wraps rustc for workspace members only, with
/// the lint arguments `cargo clippy` would hand it.
fn with_clippy(command: &mut Command) -> Result<&mut Command> {
    let sysroot = Command::new(std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into()))
        .args(["--print", "sysroot"])
        .output()
        .map_err(|e| format!("cannot run rustc --print sysroot: {e}"))?;
    let sysroot = String::from_utf8_lossy(&sysroot.stdout).trim().to_string();
    let driver = Path::new(&sysroot).join("bin").join("clippy-driver");
    if !driver.is_file() {
        return Err(format!(
            "{} not found: install clippy (`rustup component add clippy`), or run `cargo xtask \
             test --no-lint`",
            driver.display()
        ));
    }
    command.env("RUSTC_WORKSPACE_WRAPPER", driver).env("CLIPPY_ARGS", CLIPPY_ARGS);
    Ok(command)
}

/// `-D warnings` as cargo-clippy encodes its arguments for clippy-driver.
const CLIPPY_ARGS: &str = "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__";

/// Heavy dependencies (packages of `cargo tree -e normal`) that only some crates may have: OpenCV
/// and the AprilTag C library (image processing), rerun (logging), a network stack.
const HEAVY: &[&str] = &[
    "opencv",
    "apriltag-sys",
    "rerun",
    "re_sdk",
    "tokio",
    "mio",
    "hyper",
    "reqwest",
    "zenoh",
    "tonic",
    "ureq",
];

/// The crates that may have heavy dependencies, and which (their tests' included). Every other
/// workspace crate (a new one included) may have none, so that `cargo test -p kinesight-robot`
/// stays a build of seconds and changing the plant (kinesight-sim) does not build OpenCV.
const HEAVY_ALLOWED: &[(&str, &[&str])] = &[
    ("kinesight-vision", &["opencv", "apriltag-sys"]),
    // through vision: replay of video files and live cameras
    ("kinesight-dataset", &["opencv", "apriltag-sys"]),
    // openblas-src's build script depends on openblas-build, which depends on ureq (to download
    // OpenBLAS; unused with the `system` feature, and not optional upstream)
    ("kinesight-identify", &["ureq"]),
    ("kinesight-viz", &["rerun", "re_sdk", "tokio", "mio", "hyper", "reqwest", "tonic", "ureq"]),
    ("kinesight-pipeline", HEAVY),
    ("kinesight", HEAVY),
];

/// Fails when a workspace crate has a heavy dependency it is not allowed (`HEAVY_ALLOWED`), naming
/// the crate and the dependency.
fn check_layers() -> Result {
    let members = cargo_tree(&["--workspace", "--depth", "0", "-e", "normal"])?;
    let mut wrong = Vec::new();
    let mut checked = 0;
    for member in members.lines().filter_map(|l| l.split_whitespace().next()) {
        if member.is_empty() || member == "kinesight-xtask" {
            continue;
        }
        let allowed =
            HEAVY_ALLOWED.iter().find(|(name, _)| *name == member).map_or(&[][..], |(_, a)| *a);
        // dev-dependencies too: `cargo test -p MEMBER` builds them
        let tree = cargo_tree(&["--package", member, "-e", "normal,build,dev"])?;
        for package in tree.lines().filter_map(|l| l.split_whitespace().next()) {
            if HEAVY.contains(&package) && !allowed.contains(&package) {
                wrong.push(format!("{member} depends on {package}"));
            }
        }
        checked += 1;
    }
    wrong.sort();
    wrong.dedup();
    if wrong.is_empty() {
        eprintln!("xtask: layering: {checked} crates, no heavy dependency where none belongs");
        Ok(())
    } else {
        Err(format!(
            "layering: {} (heavy dependencies stay in the crates listed in xtask's HEAVY_ALLOWED)",
            wrong.join("; ")
        ))
    }
}

/// `cargo tree ARGS` with one package name per line (no tree prefix, no duplicates marker).
fn cargo_tree(args: &[&str]) -> Result<String> {
    let mut tree = cargo();
    tree.args(["tree", "--quiet", "--prefix", "none", "--format", "{p}"]).args(args);
    let out = tree.output().map_err(|e| format!("cannot start {tree:?}: {e}"))?;
    if !out.status.success() {
        return Err(format!("{tree:?} failed: {}", String::from_utf8_lossy(&out.stderr)));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

fn bench(args: &[String]) -> Result {
    let rerun = install()?;
    let mut benches = cargo();
    with_rerun(benches.args(["bench", "--workspace", "--"]).args(args), &rerun);
    status(benches)?;
    let peer = "crates/robot/benches/peer/run.sh";
    if std::path::Path::new(peer).exists() {
        let mut c = Command::new("bash");
        c.arg(peer);
        status(c)?;
    }
    Ok(())
}
