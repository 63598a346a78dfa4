//! `kinesight replay PATH` and `kinesight capture --camera N`: frames through tag detection and
//! both pose solutions, with a progress bar. PATH is a dataset folder (our format, or ViSP's rbt
//! AprilTag sequence) or a video file (OpenCV's videoio, with `--camera FILE` for its camera
//! model); `capture` reads a live camera device the same way and can record it as a dataset.
//! Missing or corrupt frames are reported by name and skipped.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use clap::Args;
use kinesight_camera::Camera;
use kinesight_dataset::{
    Dataset, DatasetWriter, Progress, ReplayConfig, ReplayEvent, ReplaySummary, Replayer,
    VideoReplay, WriterOptions,
};
use kinesight_vision::{Backend, TagFamily, VideoReader};

/// Detector and output settings shared by `replay` and `capture`.
#[derive(Args)]
pub struct DetectionArgs {
    /// Tag family.
    #[arg(long, default_value = "36h11")]
    pub family: String,
    /// Detector backend: `c` (AprilTag 3) or `kornia`.
    #[arg(long, default_value = "c")]
    pub backend: String,
    /// Side of the tags' black square (m), for poses (default: the dataset's, if it has one).
    #[arg(long)]
    pub tag_size: Option<f64>,
    /// Print one JSON object per frame and the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `kinesight replay`.
#[derive(Args)]
pub struct ReplayArgs {
    /// A dataset folder, or a video file (then --camera is needed).
    pub path: PathBuf,
    /// The camera model of a video file: a camera file (OpenCV FileStorage or ROS camera_info
    /// YAML) or the name of a shipped one (calib/cameras).
    #[arg(long)]
    pub camera: Option<String>,
    /// At most this many frames of a video.
    #[arg(long)]
    pub frames: Option<usize>,
    #[command(flatten)]
    pub detection: DetectionArgs,
}

/// Arguments of `kinesight capture`.
#[derive(Args)]
pub struct CaptureArgs {
    /// The camera device's index (`/dev/video<N>`).
    #[arg(long, default_value_t = 0)]
    pub camera: u32,
    /// The device's camera model: a camera file or a shipped name (`kinesight calibrate`
    /// makes one).
    #[arg(long)]
    pub intrinsics: String,
    /// Stop after this many frames (default: until Ctrl-C).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Record the frames read as a dataset in this folder.
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub detection: DetectionArgs,
}

fn replayer(args: &DetectionArgs) -> Result<Replayer> {
    let family: TagFamily = args.family.parse().context("--family")?;
    let backend: Backend = args.backend.parse().context("--backend")?;
    let mut config = ReplayConfig { backend, tag_size: args.tag_size, ..ReplayConfig::default() };
    config.detector.families = vec![family];
    Ok(Replayer::new(config)?)
}

/// Prints a frame (or the reason it was skipped) and redraws the progress bar.
fn printer(json: bool) -> impl FnMut(Progress, ReplayEvent<'_>) {
    move |progress, event| {
        match event {
            ReplayEvent::Frame(f) if json => println!("{}", f.to_json()),
            ReplayEvent::Frame(f) => {
                let ids: Vec<String> = f.tags.iter().map(|t| t.detection.id.to_string()).collect();
                println!("frame {} ({}): tags [{}]", f.index, f.file.display(), ids.join(", "));
            }
            ReplayEvent::Skipped(s) => eprintln!("\nskipped frame {}: {}", s.index, s.error),
        }
        eprint!("\r{}", progress.bar(40));
        let _ = std::io::stderr().flush();
    }
}

fn finish(summary: &ReplaySummary, json: bool, what: &str) -> Result<()> {
    eprintln!();
    if json {
        println!("{}", summary.to_json());
    } else {
        print!("{summary}");
    }
    if summary.processed == 0 {
        bail!("no frame of {what} could be processed");
    }
    Ok(())
}

/// Replays the dataset or the video and prints the frames and the summary.
pub fn run(args: ReplayArgs) -> Result<()> {
    let json = args.detection.json;
    let mut replayer = replayer(&args.detection)?;
    let what = args.path.display().to_string();
    let summary = if args.path.is_dir() {
        if args.camera.is_some() || args.frames.is_some() {
            bail!("--camera and --frames are for video files; a dataset has its camera.yaml");
        }
        let dataset = Dataset::open(&args.path).with_context(|| format!("opening {what}"))?;
        replayer.run(&dataset, printer(json))
    } else {
        let Some(camera) = &args.camera else {
            bail!(
                "{what}: a video carries no camera model; give one with --camera FILE (OpenCV \
                 FileStorage or ROS camera_info YAML, e.g. from `kinesight calibrate`) or the \
                 name of a shipped camera"
            );
        };
        let camera = Camera::load(camera).with_context(|| format!("camera {camera}"))?;
        let mut reader = VideoReader::open_file(&args.path)?;
        let options = VideoReplay { max_frames: args.frames, ..VideoReplay::default() };
        replayer.run_video(&mut reader, &camera, options, printer(json))
    };
    finish(&summary, json, &what)
}

/// Reads the camera device until `--frames` or Ctrl-C, printing the frames and the summary.
pub fn capture(args: CaptureArgs, stop: Arc<AtomicBool>) -> Result<()> {
    let json = args.detection.json;
    let camera = Camera::load(&args.intrinsics)
        .with_context(|| format!("--intrinsics {}", args.intrinsics))?;
    let mut replayer = replayer(&args.detection)?;
    let mut reader = VideoReader::open_device(args.camera)?;
    let mut writer = match &args.record {
        Some(dir) => Some(
            DatasetWriter::create(dir, &camera, WriterOptions::default())
                .with_context(|| format!("--record {}", dir.display()))?,
        ),
        None => None,
    };
    let options =
        VideoReplay { max_frames: args.frames, stop: Some(&stop), record: writer.as_mut() };
    let summary = replayer.run_video(&mut reader, &camera, options, printer(json));
    if let Some(w) = &writer {
        eprintln!("recorded {} frames in {}", w.frames_written(), w.dir().display());
    }
    if stop.load(Ordering::SeqCst) {
        eprintln!("interrupted");
    }
    finish(&summary, json, &format!("camera device {}", args.camera))
}
