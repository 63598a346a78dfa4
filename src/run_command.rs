//! `kinesight run [--scenario NAME|FILE]`: runs a closed-loop scenario (calib/scenarios: an arm,
//! a rendered camera, the real detector, a visual law, computed torque) through the threaded
//! pipeline and prints its summary (iterations, final feature and pose error, per-stage latency
//! percentiles, dropped frames), readably or as JSON; `--record DIR` writes the run as a
//! dataset. The run streams to rerun (kinesight-viz's entity tree): `kinesight.rrd` by default,
//! `--rrd PATH` elsewhere, `--no-rrd` not at all, `--spawn` a viewer, `--connect [URL]` a running
//! one. `--source DIR` replays a recorded dataset through the scenario's perception, law and
//! supervisor (its joint states as the arm when it has them, the camera alone otherwise) and
//! gives, per frame, the command the law would have sent. Feature-level scenarios (crates/servo/scenarios, the ViSP cases V1-V24) run too and print
//! their checks (no rerun stream). Exits non-zero when a run does not converge or fails.

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use kinesight_pipeline::scenario::{self as sim_scenario, CommandComparison};
use kinesight_pipeline::viz::{RecordingOptions, Viewer};
use kinesight_pipeline::{Mode, PipelineConfig, RecordSink, RerunSink, Sink, Summary};
use kinesight_stage::StopReason;

/// Arguments of `kinesight run`.
#[derive(Args)]
pub struct RunArgs {
    /// A shipped scenario (ibvs-apriltag, pbvs-apriltag, two-half-d-apriltag,
    /// eye-to-hand-apriltag, tracking-apriltag, moments-polygon) or a scenario file (TOML: a
    /// closed-loop one as in calib/scenarios, or a feature-level one as in crates/servo/scenarios).
    #[arg(long, default_value = sim_scenario::DEFAULT)]
    pub scenario: String,
    /// Lock step (deterministic, as fast as the machine goes) or real time (camera at its frame
    /// rate, robot loop at 1 kHz on the wall clock).
    #[arg(long, value_enum, default_value_t = ModeArg::LockStep)]
    pub mode: ModeArg,
    /// Record the run (frames, ground truth, joints) as a dataset in this folder.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Frames from elsewhere than the simulated camera: a recorded dataset `DIR`
    /// (datasets/README.md; its joints as the arm when it has them), a video file
    /// `video:FILE`, a live camera `camera:N` or a GStreamer pipeline `gst:PIPELINE` ending in
    /// appsink (OpenCV; seen through the scenario's camera model, the camera alone as the arm). The scenario gives the target, the features, the
    /// law and the robot model; the frame records' `qd_command` is the command the law
    /// computes for each frame.
    #[arg(long, value_name = "DIR|video:FILE|camera:N|gst:PIPELINE")]
    pub source: Option<String>,
    #[command(flatten)]
    pub rerun: RerunArgs,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// With --json: include every frame's record.
    #[arg(long)]
    pub frames: bool,
}

/// Where a run streams to rerun: `kinesight.rrd` unless `--rrd` or `--no-rrd`, and a viewer
/// with `--spawn` or `--connect`.
#[derive(Debug, Args)]
pub struct RerunArgs {
    /// Write the rerun recording (.rrd) here instead of kinesight.rrd.
    #[arg(long, value_name = "PATH", conflicts_with = "no_rrd")]
    pub rrd: Option<PathBuf>,
    /// Do not write a rerun recording.
    #[arg(long)]
    pub no_rrd: bool,
    /// Stream to a rerun viewer spawned for the run (rerun-sdk 0.36.3: `$KINESIGHT_RERUN`, the
    /// venv `cargo xtask install` makes, or `rerun` on PATH).
    #[arg(long, conflicts_with = "connect")]
    pub spawn: bool,
    /// Stream to a running rerun viewer (default URL rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = Viewer::DEFAULT_URL)]
    pub connect: Option<String>,
}

impl RerunArgs {
    /// The recording's options: the .rrd file unless `--no-rrd`, a viewer with `--spawn` or
    /// `--connect`; `None` when neither.
    pub fn options(&self) -> Option<RecordingOptions> {
        let rrd = (!self.no_rrd).then(|| self.rrd.clone().unwrap_or_else(|| DEFAULT_RRD.into()));
        let viewer = match (&self.connect, self.spawn) {
            (Some(url), _) => Some(Viewer::Connect(url.clone())),
            (None, true) => Some(Viewer::Spawn),
            (None, false) => None,
        };
        (rrd.is_some() || viewer.is_some()).then(|| RecordingOptions {
            rrd,
            viewer,
            ..RecordingOptions::default()
        })
    }

    /// The options when a flag asked for a recording (`--rrd`, `--spawn`, `--connect`), for
    /// the commands that do not record by default (`plan`).
    pub fn options_if_asked(&self) -> Option<RecordingOptions> {
        if self.given() { self.options() } else { None }
    }

    /// Whether any flag was given (feature-level runs, which do not stream, say so).
    fn given(&self) -> bool {
        self.rrd.is_some() || self.spawn || self.connect.is_some()
    }
}

/// Prints where the recording went.
pub fn print_rerun(options: &RecordingOptions) {
    if let Some(rrd) = &options.rrd {
        println!("  rerun:           {} (view it with `rerun {}`)", rrd.display(), rrd.display());
    }
    match &options.viewer {
        Some(Viewer::Spawn) => println!("  rerun:           streamed to a spawned viewer"),
        Some(Viewer::Connect(url)) => println!("  rerun:           streamed to {url}"),
        None => {}
    }
}

/// `--mode`.
#[derive(Clone, Copy, ValueEnum)]
pub enum ModeArg {
    /// Deterministic.
    LockStep,
    /// Wall clock.
    RealTime,
}

/// Runs the scenario and prints its report.
pub fn run(args: RunArgs) -> Result<()> {
    let shipped = sim_scenario::SHIPPED.iter().any(|(n, _)| *n == args.scenario);
    if !shipped && is_feature_level(&args.scenario)? {
        return run_feature_level(&args);
    }
    let scenario = sim_scenario::Scenario::load(&args.scenario)?;
    let config = PipelineConfig {
        mode: match args.mode {
            ModeArg::LockStep => Mode::LockStep,
            ModeArg::RealTime => Mode::RealTime,
        },
        ..PipelineConfig::default()
    };
    let shutdown = config.shutdown.clone();
    // a second Ctrl-C is not caught again: the default handler ends the process
    let _ = ctrlc::set_handler(move || shutdown.store(true, Ordering::SeqCst));
    let mut sinks: Vec<Box<dyn Sink>> = Vec::new();
    if let Some(dir) = &args.record {
        sinks.push(Box::new(RecordSink::new(dir)));
    }
    let rerun = args.rerun.options();
    if let Some(options) = &rerun {
        sinks.push(Box::new(RerunSink::new(options.clone())));
    }
    let (summary, commands) = match &args.source {
        None => {
            let stages =
                scenario.build().with_context(|| format!("setting up {}", args.scenario))?;
            (kinesight_pipeline::run(stages.into_stages(), &config, sinks), None)
        }
        Some(source) => run_on_source(source, &scenario, &config, sinks)?,
    };
    let summary = summary.with_context(|| format!("running {}", scenario.origin))?;
    if args.json {
        let mut v = serde_json::to_value(&summary)?;
        if !args.frames
            && let Some(report) = v.get_mut("report").and_then(|r| r.as_object_mut())
        {
            report.remove("frames");
        }
        if let (Some(c), Some(object)) = (&commands, v.as_object_mut()) {
            object.insert("recorded_commands".into(), serde_json::to_value(c)?);
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_summary(&summary, args.record.as_ref(), rerun.as_ref());
        if let Some(c) = &commands {
            println!(
                "  recorded commands: {} frames compared, largest difference {:.3e}",
                c.frames, c.max_difference
            );
        }
    }
    match &summary.report.stop {
        StopReason::Converged => Ok(()),
        // a replay computes a command for every recorded frame: reaching the end is its goal
        StopReason::EndOfSource if args.source.is_some() => Ok(()),
        StopReason::MaxIterations => bail!(
            "{} did not converge in {} frames",
            summary.report.name,
            summary.report.iterations
        ),
        other => bail!(
            "{} stopped at frame {}: {other}; the arm was stopped",
            summary.report.name,
            summary.report.iterations
        ),
    }
}

/// A run on another source, and how its commands compare with those a recording holds.
type SourceRun = (Result<Summary, kinesight_pipeline::PipelineError>, Option<CommandComparison>);

/// The scenario's perception and law on frames from `source` (`DIR`, `video:FILE`,
/// `camera:N`, `gst:PIPELINE`).
fn run_on_source(
    source: &str,
    scenario: &sim_scenario::Scenario,
    config: &PipelineConfig,
    sinks: Vec<Box<dyn Sink>>,
) -> Result<SourceRun> {
    let (spec, origin) = (&scenario.spec, scenario.origin.as_str());
    let context = || format!("setting up {origin} on {source}");
    let reader = if let Some(file) = source.strip_prefix("video:") {
        kinesight_vision::VideoReader::open_file(file)?
    } else if let Some(pipeline) = source.strip_prefix("gst:") {
        kinesight_vision::VideoReader::open_gstreamer(pipeline)?
    } else if let Some(index) = source.strip_prefix("camera:") {
        let index: u32 =
            index.parse().with_context(|| format!("camera:{index}: not a device number"))?;
        kinesight_vision::VideoReader::open_device(index)?
    } else {
        let dataset = kinesight_dataset::Dataset::open(source)?;
        let recorded = dataset.clone();
        let stages = sim_scenario::build_replay(spec, origin, dataset).with_context(context)?;
        let summary = kinesight_pipeline::run(stages.into_stages(), config, sinks);
        let commands = summary
            .as_ref()
            .ok()
            .and_then(|s| sim_scenario::compare_commands(&s.report, &recorded));
        return Ok((summary, commands));
    };
    let camera = kinesight_camera::Camera::load(&spec.camera.file)?;
    let frames = kinesight_dataset::VideoFrameSource::new(
        reader,
        camera.width as usize,
        camera.height as usize,
    );
    let name = format!("{} (on {source})", spec.name);
    let stages = sim_scenario::build_on_source(spec, origin, name, frames, camera, None)
        .with_context(context)?;
    Ok((kinesight_pipeline::run(stages.into_stages(), config, sinks), None))
}

/// Where the run's rerun recording goes without `--rrd`.
const DEFAULT_RRD: &str = "kinesight.rrd";

fn print_summary(s: &Summary, record: Option<&PathBuf>, rerun: Option<&RecordingOptions>) {
    let r = &s.report;
    println!("scenario {} ({:?} mode)", r.name, s.mode);
    println!(
        "  stop:            {:?} after {} frames ({:.2} s simulated, {:.2} s wall)",
        r.stop,
        r.iterations,
        r.frames.last().map_or(0.0, |f| f.time),
        s.wall_time
    );
    println!("  feature error:   {:.4} px (largest image-point error)", r.final_image_error_px);
    println!(
        "  pose error:      {:.4} mm, {:.4} deg (true camera_from_target vs desired)",
        1e3 * r.final_translation_error,
        r.final_rotation_error_deg
    );
    if r.max_velocity_tracking_error.is_nan() {
        println!("  joint tracking:  none (the arm is a recording or the camera alone)");
    } else {
        println!(
            "  joint tracking:  velocity error max {:.3e} rad/s, rms {:.3e} rad/s; {} joint-stop \
             hits",
            r.max_velocity_tracking_error, r.rms_velocity_tracking_error, r.joint_limit_hits
        );
    }
    let l = &s.latency;
    println!("  latency (ms)      p50      p90      p99      max");
    for (name, p) in [
        ("render", l.render),
        ("perceive", l.perceive),
        ("law", l.decide),
        ("frame->command", l.frame_to_command),
    ] {
        println!(
            "    {name:<14} {:>7.3}  {:>7.3}  {:>7.3}  {:>7.3}",
            1e3 * p.p50,
            1e3 * p.p90,
            1e3 * p.p99,
            1e3 * p.max
        );
    }
    let d = s.dropped;
    println!(
        "  dropped:         {} states, {} frames, {} measurements, {} commands, {} log entries",
        d.states, d.frames, d.measurements, d.commands, d.logs
    );
    for e in &s.events {
        println!("  event t={:.3} s: {:?}: {}", e.time, e.kind, e.message);
    }
    if let Some(dir) = record {
        println!("  recorded:        {}", dir.display());
    }
    if let Some(rerun) = rerun {
        print_rerun(rerun);
    }
}

/// Whether a scenario file is a feature-level one (a `[simulator]` table, no `[camera]`).
fn is_feature_level(path: &str) -> Result<bool> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {path}"))?;
    let value: toml::Table = toml::from_str(&text).with_context(|| format!("parsing {path}"))?;
    Ok(value.contains_key("simulator") && !value.contains_key("camera"))
}

fn run_feature_level(args: &RunArgs) -> Result<()> {
    if args.rerun.given() {
        eprintln!("note: feature-level scenarios are not streamed to rerun (no images, no robot)");
    }
    let path = PathBuf::from(&args.scenario);
    let scenario = kinesight_servo::scenario::Scenario::from_file(&path)?;
    let report = scenario.run().with_context(|| format!("running scenario {}", path.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
    }
    if !report.passed() {
        bail!("scenario {} ({}) does not meet its expectations", report.name, path.display());
    }
    Ok(())
}
