//! `kinesight calibrate --images 'DIR/*.jpg' --board 9x6 --square 0.025 [--out cam.yaml]`:
//! chessboard calibration (OpenCV's corner finder with sub-pixel refinement and its solver),
//! per-view reprojection errors, views without a board reported and skipped.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use kinesight_vision::calib::{
    Chessboard, ImageCalibrationOptions, Progress, calibrate_from_images,
};
use serde_json::json;

/// Arguments of `kinesight calibrate`.
#[derive(Args)]
pub struct CalibrateArgs {
    /// The images: files, or a pattern with `*` and `?` in its file name (quote it), e.g.
    /// `'calib/left*.jpg'`.
    #[arg(long, num_args = 1.., required = true)]
    pub images: Vec<String>,
    /// Inner corners of the board, columns x rows (OpenCV's pattern size), e.g. 9x6.
    #[arg(long)]
    pub board: String,
    /// Side of a square (m).
    #[arg(long)]
    pub square: f64,
    /// Estimate fx and fy separately (by default their ratio is fixed at 1, as OpenCV's
    /// calibration sample does).
    #[arg(long)]
    pub free_aspect_ratio: bool,
    /// Write the camera here (OpenCV FileStorage YAML).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the calibration and prints its report.
pub fn run(args: CalibrateArgs) -> Result<()> {
    let (cols, rows) = args
        .board
        .split_once(['x', 'X'])
        .and_then(|(c, r)| Some((c.trim().parse().ok()?, r.trim().parse().ok()?)))
        .with_context(|| format!("--board {:?}: expected COLSxROWS, e.g. 9x6", args.board))?;
    let board = Chessboard::new(cols, rows, args.square).context("--board / --square")?;
    let mut paths = Vec::new();
    for pattern in &args.images {
        paths.extend(expand(pattern)?);
    }
    if paths.is_empty() {
        bail!("--images {:?}: no file matches", args.images);
    }
    let mut options = ImageCalibrationOptions::default();
    if !args.free_aspect_ratio {
        options.calibration.fix_aspect_ratio = Some(1.0);
    }
    let report = calibrate_from_images(&paths, &board, &options, |p| match p {
        Progress::View { index, total, path, rejected } => eprintln!(
            "[{:>3}/{total}] {}: {}",
            index + 1,
            path.display(),
            rejected.map_or("board found".to_string(), |r| format!("left out: {r}"))
        ),
        Progress::Calibrating { .. } => eprintln!("calibrating..."),
    })?;
    if let Some(out) = &args.out {
        report.save_yaml(out).with_context(|| format!("writing {}", out.display()))?;
    }
    let k = &report.camera.intrinsics;
    if args.json {
        let views: Vec<_> = report
            .views
            .iter()
            .map(|v| json!({"path": v.path, "rms": v.rms, "max_error": v.max_error}))
            .collect();
        let rejected: Vec<_> = report
            .rejected
            .iter()
            .map(|r| json!({"path": r.path, "reason": r.reason.to_string()}))
            .collect();
        let out = json!({
            "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
            "distortion": format!("{:?}", report.camera.distortion),
            "rms": report.rms,
            "intrinsics_std": report.intrinsics_std,
            "views": views,
            "rejected": rejected,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} views used, {} left out, RMS reprojection error {:.4} px",
            report.views.len(),
            report.rejected.len(),
            report.rms
        );
        println!("fx {:.4}  fy {:.4}  cx {:.4}  cy {:.4}", k.fx, k.fy, k.cx, k.cy);
        println!("distortion {:?}", report.camera.distortion);
        for v in &report.views {
            println!("  {}: rms {:.4} px, max {:.4} px", v.path.display(), v.rms, v.max_error);
        }
        for r in &report.rejected {
            println!("  {}: left out ({})", r.path.display(), r.reason);
        }
        if let Some(out) = &args.out {
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}

/// A file, or the files of a directory whose names match a `*`/`?` pattern, sorted.
fn expand(pattern: &str) -> Result<Vec<PathBuf>> {
    let path = Path::new(pattern);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    if !name.contains(['*', '?']) {
        return Ok(vec![path.to_path_buf()]);
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("--images {pattern:?}: cannot list {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().is_some_and(|n| wildcard(&name, &n.to_string_lossy())))
        .collect();
    out.sort();
    Ok(out)
}

/// `*` matches any run of characters, `?` one character.
fn wildcard(pattern: &str, text: &str) -> bool {
    let (p, t): (Vec<char>, Vec<char>) = (pattern.chars().collect(), text.chars().collect());
    // dp over the pattern: reachable[j] = pattern[..i] matches text[..j]
    let mut reachable = vec![false; t.len() + 1];
    reachable[0] = true;
    for c in p {
        let mut next = vec![false; t.len() + 1];
        for j in 0..=t.len() {
            if !reachable[j] {
                continue;
            }
            match c {
                '*' => next[j..].iter_mut().for_each(|x| *x = true),
                '?' if j < t.len() => next[j + 1] = true,
                c if j < t.len() && t[j] == c => next[j + 1] = true,
                _ => {}
            }
        }
        reachable = next;
    }
    reachable[t.len()]
}

#[cfg(test)]
mod tests {
    use super::wildcard;

    #[test]
    fn wildcards() {
        assert!(wildcard("left*.jpg", "left01.jpg"));
        assert!(wildcard("left??.jpg", "left01.jpg"));
        assert!(!wildcard("left?.jpg", "left01.jpg"));
        assert!(!wildcard("left*.jpg", "right01.jpg"));
        assert!(wildcard("*", ""));
    }
}
