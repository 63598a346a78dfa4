//! `kinesight press`: the vision-then-force scenario (kinesight-pipeline's `PressScenario`): IBVS on a
//! rendered AprilTag brings a probe above a plate, a guarded approach finds the plate, then
//! parallel hybrid control presses 10 N while sliding 5 cm. Prints the report (the peak force at
//! the switch, the force held while sliding) and streams it to rerun: forces (true, measured,
//! set point), the tip's clearance, slide and position, the vision phase's errors, the tip's path
//! in 3-D, and each phase change as an event.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use kinesight_pipeline::scenario::{PressOutcome, PressPhase, PressReport, PressScenario};
use kinesight_pipeline::viz::{Color, Recording, RecordingOptions, Track3};
use nalgebra::Point3;

use crate::run_command::{RerunArgs, print_rerun};

/// Arguments of `kinesight press`.
#[derive(Args)]
pub struct PressArgs {
    /// A vision-then-force scenario file (TOML, the layout of kinesight-pipeline's PRESS_PLATE);
    /// default: the shipped press-plate.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    #[command(flatten)]
    pub rerun: RerunArgs,
    /// Print the report as JSON (without the per-period records unless --records).
    #[arg(long)]
    pub json: bool,
    /// With --json: include every record.
    #[arg(long)]
    pub records: bool,
}

/// Runs the scenario, streams it, prints the report; fails when a phase did not complete.
pub fn run(args: PressArgs) -> Result<()> {
    let scenario = match &args.scenario {
        Some(path) => PressScenario::from_file(path)?,
        None => PressScenario::plate()?,
    };
    let report = scenario.run().with_context(|| format!("running {}", scenario.origin))?;
    let rerun = args.rerun.options();
    if let Some(options) = &rerun {
        log(&report, options).context("streaming to rerun")?;
    }
    if args.json {
        let mut v = serde_json::to_value(&report)?;
        if !args.records {
            v.as_object_mut().map(|o| o.remove("records"));
            if let Some(vision) = v.get_mut("vision").and_then(|v| v.as_object_mut()) {
                vision.remove("frames");
            }
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print(&report);
        if let Some(options) = &rerun {
            print_rerun(options);
        }
    }
    match &report.outcome {
        PressOutcome::Completed => Ok(()),
        PressOutcome::VisionStopped { stop } => bail!("the vision phase stopped: {stop:?}"),
        PressOutcome::NoContact => bail!("the guarded approach never felt the plate"),
    }
}

fn print(r: &PressReport) {
    let v = &r.vision;
    println!("scenario {}", r.name);
    println!(
        "  vision:          {:?} after {} frames, {:.3} px, gap to the plate {:.2} mm (designed {:.2} mm)",
        v.stop,
        v.iterations,
        v.final_image_error_px,
        1e3 * r.gap_at_switch,
        1e3 * r.designed_gap
    );
    match r.contact_at {
        Some(t) => println!("  contact at:      {t:.3} s (vision ended at {:.3} s)", r.vision_end),
        None => println!("  contact:         none"),
    }
    println!("  peak force at the switch: {:.2} N", r.peak_force_at_switch);
    println!(
        "  while sliding {:.1} mm: {:.3} to {:.3} N (largest error {:.3} N)",
        1e3 * r.slid,
        r.slide_force_range.0,
        r.slide_force_range.1,
        r.slide_force_error
    );
}

/// Entity paths of the press recording.
const FORCE_TRUE: &str = "plots/force/true";
const FORCE_MEASURED: &str = "plots/force/measured";
const FORCE_REFERENCE: &str = "plots/force/reference";
const CLEARANCE: &str = "plots/tip/clearance_mm";
const SLID: &str = "plots/tip/slid_mm";
const TIP_POSITION: &str = "plots/tip/position";
const VISION_ERROR: &str = "plots/vision/image_error_px";
const VISION_POSE_ERROR: &str = "plots/vision/pose_error";
const TIP: &str = "world/tip";
const TIP_PATH: &str = "world/tip_path";
const EVENTS: &str = "events";

/// Streams a finished run: one row per record (a camera frame in the vision phase, a control
/// period after it) on the `frame` timeline (the record's number) and `sim_time`.
fn log(report: &PressReport, options: &RecordingOptions) -> Result<()> {
    let mut options = options.clone();
    options.name.get_or_insert_with(|| report.name.clone());
    let rec = Recording::open(&options)?;
    rec.log_world_z_up("world")?;
    rec.log_series_names(TIP_POSITION, &["x", "y", "z"])?;
    rec.log_series_names(VISION_POSE_ERROR, &["translation_mm", "rotation_deg"])?;
    let mut path = Track3::new(TIP_PATH, Color::PATH);
    let mut phase: Option<PressPhase> = None;
    let mut vision_frames = report.vision.frames.iter();
    let mut contact = report.contact_at;
    for (k, r) in report.records.iter().enumerate() {
        rec.set_time(k as u64, r.time)?;
        if phase != Some(r.phase) {
            let level = if r.phase == PressPhase::Vision { "INFO" } else { "WARN" };
            rec.log_text(EVENTS, &format!("phase {:?} from {:.3} s", r.phase, r.time), level)?;
            phase = Some(r.phase);
        }
        if r.phase == PressPhase::Vision
            && let Some(f) = vision_frames.next()
        {
            rec.log_scalars(VISION_ERROR, &[f.image_error_px])?;
            rec.log_scalars(VISION_POSE_ERROR, &[1e3 * f.translation_error, f.rotation_error_deg])?;
        }
        rec.log_scalars(FORCE_TRUE, &[r.normal_force])?;
        rec.log_scalars(FORCE_MEASURED, &[r.measured_force])?;
        if let Some(reference) = r.force_reference {
            rec.log_scalars(FORCE_REFERENCE, &[reference])?;
        }
        rec.log_scalars(CLEARANCE, &[1e3 * r.clearance])?;
        rec.log_scalars(SLID, &[1e3 * r.slid])?;
        rec.log_scalars(TIP_POSITION, &r.tip_position)?;
        if let Some(t) = contact.filter(|t| r.time >= *t) {
            let peak = report.peak_force_at_switch;
            let text = format!("contact at {t:.3} s; peak force at the switch {peak:.2} N");
            rec.log_text(EVENTS, &text, "INFO")?;
            contact = None;
        }
        let tip = Point3::from(r.tip_position);
        rec.log_points3d(TIP, [tip], Color::DETECTED, 0.004)?;
        path.push_point(&tip);
        // the whole path every 50 records (every frame would log it quadratically)
        if k % 50 == 49 || k + 1 == report.records.len() {
            path.log(&rec)?;
        }
    }
    rec.finish()?;
    Ok(())
}
