//! `kinesight replay DIR`: every frame of a dataset (our format, or ViSP's rbt AprilTag
//! sequence) through tag detection and both pose solutions, with a progress bar; missing or
//! corrupt frames are reported by name and skipped.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use kinesight_dataset::{Dataset, ReplayConfig, ReplayEvent, replay};
use kinesight_vision::{Backend, TagFamily};

/// Arguments of `kinesight replay`.
#[derive(Args)]
pub struct ReplayArgs {
    /// The dataset folder.
    pub dir: PathBuf,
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

/// Replays the dataset and prints the frames and the summary.
pub fn run(args: ReplayArgs) -> Result<()> {
    let dataset =
        Dataset::open(&args.dir).with_context(|| format!("opening {}", args.dir.display()))?;
    let family: TagFamily = args.family.parse().context("--family")?;
    let backend: Backend = args.backend.parse().context("--backend")?;
    let mut config = ReplayConfig { backend, tag_size: args.tag_size, ..ReplayConfig::default() };
    config.detector.families = vec![family];
    let json = args.json;
    let summary = replay(&dataset, config, |progress, event| {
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
    })?;
    eprintln!();
    if json {
        println!("{}", summary.to_json());
    } else {
        print!("{summary}");
    }
    if summary.processed == 0 {
        bail!("no frame of {} could be processed", args.dir.display());
    }
    Ok(())
}
