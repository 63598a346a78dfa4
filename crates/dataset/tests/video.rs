//! Video input (OpenCV's videoio): ViSP's real AprilTag-grid sequence written to a Motion-JPEG
//! AVI and replayed from it keeps every tag within 0.5 px of ViSP's corners (the bound
//! for this sequence); timestamps follow the frame rate; what a video replay records replays
//! identically as a dataset; bad sources and frame sizes are reported by name.

use crate::common;

use std::path::Path;
use std::sync::atomic::AtomicBool;

use kinesight_dataset::{
    Dataset, DatasetError, DatasetWriter, FrameReport, ReplayConfig, ReplayEvent, ReplaySummary,
    Replayer, VideoReplay, WriterOptions, replay,
};
use kinesight_vision::{DetectorConfig, VideoReader, VideoWriter};

const FPS: f64 = 10.0;

/// ViSP's detector settings (tag36h11, quad_decimate 1).
fn visp_config() -> ReplayConfig {
    ReplayConfig {
        detector: DetectorConfig { decimation: 1.0, ..DetectorConfig::default() },
        ..ReplayConfig::default()
    }
}

/// The sequence's frames into `path` as MJPEG at FPS.
fn write_video(ds: &Dataset, path: &Path) {
    let cam = ds.camera();
    let mut w = VideoWriter::mjpeg(path, cam.width as usize, cam.height as usize, FPS).unwrap();
    for k in 0..ds.len() {
        w.write(&ds.load_frame(k).unwrap()).unwrap();
    }
    assert_eq!(w.frames_written(), ds.len() as u64);
    w.finish().unwrap();
}

fn run_video(
    path: &Path,
    ds: &Dataset,
    options: VideoReplay<'_>,
) -> (Vec<FrameReport>, ReplaySummary) {
    let mut reader = VideoReader::open_file(path).unwrap();
    let mut replayer = Replayer::new(visp_config()).unwrap();
    let mut reports = Vec::new();
    let summary = replayer.run_video(&mut reader, ds.camera(), options, |_, ev| match ev {
        ReplayEvent::Frame(r) => reports.push(r.clone()),
        ReplayEvent::Skipped(s) => panic!("frame skipped: {}", s.error),
    });
    (reports, summary)
}

#[test]
fn visp_sequence_from_a_video_keeps_corners_within_half_pixel() {
    let Some(dir) = common::visp_sequence() else { return };
    let ds = Dataset::open(&dir).unwrap();
    let scratch = common::scratch();
    let video = scratch.path().join("sequence.avi");
    write_video(&ds, &video);

    let reader = VideoReader::open_file(&video).unwrap();
    assert_eq!(reader.fps(), Some(FPS));
    assert_eq!(reader.frame_count(), Some(ds.len()));
    drop(reader);

    let (reports, summary) = run_video(&video, &ds, VideoReplay::default());
    assert_eq!((summary.frames, summary.processed), (5, 5), "{summary}");
    assert_eq!(summary.detections, 35, "{summary}");
    let seq = ds.visp_rbt().unwrap();
    let mut worst: f64 = 0.0;
    // the same frames as lossless PNG, for the share of the error MJPEG adds
    let (mut png_reports, mut worst_vs_png) = (Vec::new(), 0.0f64);
    replay(&ds, visp_config(), |_, ev| {
        if let ReplayEvent::Frame(r) = ev {
            png_reports.push(r.clone());
        }
    })
    .unwrap();
    for (k, r) in reports.iter().enumerate() {
        assert_eq!(r.index, k as u64);
        assert_eq!(r.file.to_string_lossy(), format!("{}#{k}", video.display()));
        let t = r.timestamp.unwrap();
        assert!((t - k as f64 / FPS).abs() < 1e-6, "frame {k}: timestamp {t}");
        // the video's frame k is the sequence's k-th frame (ViSP's index 0..4)
        let refs = seq.reference(ds.frames()[k].index);
        let mut ids: Vec<u32> = r.tags.iter().map(|t| t.detection.id).collect();
        ids.sort();
        assert_eq!(ids, refs.iter().map(|t| t.id).collect::<Vec<_>>(), "frame {k}: ids");
        for rt in refs {
            let tag = r.tags.iter().find(|t| t.detection.id == rt.id).unwrap();
            let png = png_reports[k].tags.iter().find(|t| t.detection.id == rt.id).unwrap();
            for ((c, c_ref), c_png) in
                tag.detection.corners.iter().zip(&rt.corners).zip(&png.detection.corners)
            {
                worst = worst.max((c - c_ref).norm());
                worst_vs_png = worst_vs_png.max((c - c_png).norm());
            }
        }
    }
    eprintln!(
        "video replay: worst corner error {worst:.3} px vs ViSP, {worst_vs_png:.3} px vs the \
         PNG frames; {summary}"
    );
    assert!(worst <= 0.5, "corner error {worst} px");
}

#[test]
fn a_video_replay_records_a_dataset_that_replays_identically() {
    let Some(dir) = common::visp_sequence() else { return };
    let ds = Dataset::open(&dir).unwrap();
    let scratch = common::scratch();
    let video = scratch.path().join("sequence.avi");
    write_video(&ds, &video);
    let recorded = scratch.path().join("recorded");
    let mut writer =
        DatasetWriter::create(&recorded, ds.camera(), WriterOptions::default()).unwrap();
    let stop = AtomicBool::new(false);
    let options = VideoReplay { max_frames: Some(3), stop: Some(&stop), record: Some(&mut writer) };
    let (from_video, summary) = run_video(&video, &ds, options);
    assert_eq!(summary.frames, 3, "--frames 3: {summary}");
    assert_eq!(writer.frames_written(), 3);
    drop(writer);

    let again = Dataset::open(&recorded).unwrap();
    assert_eq!(again.len(), 3);
    let mut from_dataset = Vec::new();
    replay(&again, visp_config(), |_, ev| {
        if let ReplayEvent::Frame(r) = ev {
            from_dataset.push(r.clone());
        }
    })
    .unwrap();
    for (a, b) in from_video.iter().zip(&from_dataset) {
        assert_eq!(a.timestamp, b.timestamp);
        let corners = |r: &FrameReport| -> Vec<_> {
            r.tags.iter().map(|t| (t.detection.id, t.detection.corners)).collect()
        };
        // the recorder stores the decoded pixels losslessly: the same detections, bit for bit
        assert_eq!(corners(a), corners(b), "frame {}", a.index);
    }
}

#[test]
fn a_raised_stop_flag_ends_the_replay_before_the_first_frame() {
    let Some(dir) = common::visp_sequence() else { return };
    let ds = Dataset::open(&dir).unwrap();
    let scratch = common::scratch();
    let video = scratch.path().join("sequence.avi");
    write_video(&ds, &video);
    let stop = AtomicBool::new(true);
    let (_, summary) =
        run_video(&video, &ds, VideoReplay { stop: Some(&stop), ..Default::default() });
    assert_eq!((summary.frames, summary.processed), (0, 0));
}

#[test]
fn frames_of_another_size_than_the_camera_are_skipped_with_the_reason() {
    let Some(dir) = common::visp_sequence() else { return };
    let ds = Dataset::open(&dir).unwrap();
    let scratch = common::scratch();
    let video = scratch.path().join("sequence.avi");
    write_video(&ds, &video);
    let mut camera = *ds.camera();
    camera.width = 800;
    let mut reader = VideoReader::open_file(&video).unwrap();
    let mut replayer = Replayer::new(visp_config()).unwrap();
    let summary = replayer.run_video(&mut reader, &camera, VideoReplay::default(), |_, _| {});
    assert_eq!((summary.frames, summary.processed, summary.skipped.len()), (5, 0, 5));
    let reason = summary.skipped[0].error.to_string();
    assert!(reason.contains("640x480") && reason.contains("800x480"), "{reason}");
}

#[test]
fn bad_sources_are_refused_by_name() {
    let scratch = common::scratch();
    let missing = scratch.path().join("missing.avi");
    let err = VideoReader::open_file(&missing).unwrap_err().to_string();
    assert!(err.contains("missing.avi") && err.contains("no such file"), "{err}");
    let not_video = scratch.path().join("notes.avi");
    std::fs::write(&not_video, "not a video").unwrap();
    let err = VideoReader::open_file(&not_video).unwrap_err().to_string();
    assert!(err.contains("notes.avi"), "{err}");
    // no machine this runs on has 90 cameras
    let err = VideoReader::open_device(89).unwrap_err().to_string();
    assert!(err.contains("/dev/video89"), "{err}");
    // a video given where a dataset folder is expected
    let err = Dataset::open(&not_video).unwrap_err();
    assert!(matches!(err, DatasetError::VideoUnsupported { .. }), "{err}");
    assert!(err.to_string().contains("--camera"), "{err}");
    // the writer: a folder that does not exist, a frame of the wrong size
    let err = VideoWriter::mjpeg(scratch.path().join("no/such/dir.avi"), 64, 48, 10.0).unwrap_err();
    assert!(err.to_string().contains("dir.avi"), "{err}");
    let mut w = VideoWriter::mjpeg(scratch.path().join("small.avi"), 64, 48, 10.0).unwrap();
    let err = w.write(&kinesight_vision::GrayImage::filled(32, 48, 0)).unwrap_err().to_string();
    assert!(err.contains("32x48") && err.contains("64x48"), "{err}");
    assert!(VideoWriter::mjpeg(scratch.path().join("x.avi"), 64, 48, 0.0).is_err());
}
