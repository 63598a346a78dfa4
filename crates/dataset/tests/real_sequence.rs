//! Replay of ViSP's real AprilTag-grid sequence (../shared/testdata/visp-images-rbt-apriltag-seq,
//! SOURCE.txt): read in place through the importer and after a one-time conversion; every tag
//! ViSP detected is found in every frame with corners within 0.5 px of ViSP's.

use crate::common;

use kinesight_dataset::visp_rbt::{self, VispRbtSequence};
use kinesight_dataset::{
    Dataset, FrameReport, Layout, ReplayConfig, ReplayEvent, ReplaySummary, TagPose, replay,
};
use kinesight_vision::{Backend, DetectorConfig};

/// ViSP's detector settings (vpDetectorAprilTag: tag36h11, quad_decimate 1).
fn visp_config(backend: Backend) -> ReplayConfig {
    ReplayConfig {
        backend,
        detector: DetectorConfig { decimation: 1.0, ..DetectorConfig::default() },
        ..ReplayConfig::default()
    }
}

fn run(ds: &Dataset, config: ReplayConfig) -> (Vec<FrameReport>, ReplaySummary) {
    let mut reports = Vec::new();
    let mut progress = Vec::new();
    let summary = replay(ds, config, |p, ev| {
        progress.push(p.done);
        match ev {
            ReplayEvent::Frame(r) => reports.push(r.clone()),
            ReplayEvent::Skipped(s) => panic!("frame skipped: {}", s.error),
        }
    })
    .unwrap();
    assert_eq!(progress, (1..=ds.len()).collect::<Vec<_>>(), "progress callback");
    (reports, summary)
}

/// The worst corner distance to ViSP's reference over all frames; panics if a reference tag is
/// missed or an extra tag is found.
fn worst_corner_error(reports: &[FrameReport], seq: &VispRbtSequence, label: &str) -> f64 {
    let mut worst: f64 = 0.0;
    for r in reports {
        let refs = seq.reference(r.index);
        assert!(!refs.is_empty(), "{label}: frame {} has no reference", r.index);
        let mut ids: Vec<u32> = r.tags.iter().map(|t| t.detection.id).collect();
        ids.sort();
        let ref_ids: Vec<u32> = refs.iter().map(|t| t.id).collect();
        assert_eq!(ids, ref_ids, "{label}: frame {}: tag ids", r.index);
        for rt in refs {
            let t = r.tags.iter().find(|t| t.detection.id == rt.id).unwrap();
            for (c, c_ref) in t.detection.corners.iter().zip(&rt.corners) {
                worst = worst.max((c - c_ref).norm());
            }
        }
    }
    worst
}

#[test]
fn visp_sequence_in_place_corners_within_half_pixel() {
    let Some(dir) = common::visp_sequence() else { return };
    let ds = Dataset::open(&dir).unwrap();
    assert_eq!(ds.layout(), Layout::VispRbt);
    assert_eq!(ds.len(), 5, "SOURCE.txt: frames 0000..0004 copied");
    assert_eq!(ds.tag_size(), Some(0.0955));
    let cam = ds.camera();
    assert_eq!((cam.width, cam.height), (640, 480));
    assert_eq!(cam.intrinsics.fx, 607.178466796875);
    assert_eq!(cam.intrinsics.cy, 241.91822814941406);
    let seq = ds.visp_rbt().unwrap();
    assert_eq!(seq.references.len(), 99);
    for backend in [Backend::C, Backend::Kornia] {
        let (reports, summary) = run(&ds, visp_config(backend));
        let worst = worst_corner_error(&reports, seq, backend.name());
        eprintln!("{backend}: worst corner error {worst:.3} px; {summary}");
        assert!(worst <= 0.5, "{backend}: corner error {worst} px");
        assert_eq!((summary.frames, summary.processed), (5, 5));
        assert!(summary.skipped.is_empty());
        assert_eq!(summary.detection_rate(), Some(1.0));
        assert_eq!(summary.detections, 35);
        assert_eq!(summary.pose_failures, 0);
    }
}

/// Our best pose of each tag against ViSP's `cMo` for it. ViSP computed its poses from corners
/// in the AprilTag library's +0.5 px convention: a shift of 0.5 px, at about 1 m and
/// f = 607 px, is 0.8 mm per axis, so the poses differ by a millimetre or two (measured: at most
/// 2.7 mm and 8.2 mrad); the bound is 3 mm and 10 mrad.
#[test]
fn visp_sequence_poses_match_visp() {
    let Some(dir) = common::visp_sequence() else { return };
    let ds = Dataset::open(&dir).unwrap();
    let seq = ds.visp_rbt().unwrap();
    let (reports, _) = run(&ds, visp_config(Backend::C));
    let (mut dt_max, mut dr_max): (f64, f64) = (0.0, 0.0);
    for r in &reports {
        for rt in seq.reference(r.index) {
            let t = r.tags.iter().find(|t| t.detection.id == rt.id).unwrap();
            let TagPose::Solved(p) = &t.pose else { panic!("frame {}: {:?}", r.index, t.pose) };
            let ours = &p.best.camera_from_object;
            let theirs = &rt.camera_from_tag;
            dt_max = dt_max.max((ours.translation.vector - theirs.translation.vector).norm());
            dr_max = dr_max.max((ours.rotation.inverse() * theirs.rotation).angle());
            assert!(p.best.reprojection_error < 0.5, "{}", p.best.reprojection_error);
        }
    }
    eprintln!("pose vs ViSP cMo: {dt_max:.2e} m, {dr_max:.2e} rad");
    assert!(dt_max < 3e-3 && dr_max < 1e-2, "{dt_max} m, {dr_max} rad");
}

/// One-time conversion to the kinesight layout: frames copied byte for byte, the grid poses as
/// exact ground truth, and a replay identical to the one in place.
#[test]
fn visp_sequence_converted_replays_identically() {
    let Some(dir) = common::visp_sequence() else { return };
    let tmp = common::scratch();
    let dst = tmp.path().join("rbt");
    let converted = visp_rbt::convert(&dir, &dst).unwrap();
    assert_eq!(converted.layout(), Layout::Kinesight);
    let in_place = Dataset::open(&dir).unwrap();
    assert_eq!(converted.camera(), in_place.camera());
    assert_eq!(converted.len(), in_place.len());
    for (k, (a, b)) in converted.frames().iter().zip(in_place.frames()).enumerate() {
        assert_eq!(a.index, b.index);
        assert_eq!(a.timestamp, None);
        assert_eq!(a.camera_from_target, b.camera_from_target, "ground truth, exactly");
        assert!(a.camera_from_target.is_some());
        let bytes_a = std::fs::read(converted.frame_path(k)).unwrap();
        let bytes_b = std::fs::read(in_place.frame_path(k)).unwrap();
        assert!(bytes_a == bytes_b, "frame {k}: copied bytes differ");
    }
    // the converted dataset reopens by itself through the generic entry point
    let reopened = Dataset::open(&dst).unwrap();
    assert_eq!(reopened.frames(), converted.frames());

    let config = ReplayConfig { tag_size: Some(0.0955), ..visp_config(Backend::C) };
    let (a, _) = run(&converted, config.clone());
    let (b, _) = run(&in_place, config);
    for (ra, rb) in a.iter().zip(&b) {
        assert_eq!(ra.index, rb.index);
        assert_eq!(ra.tags, rb.tags, "frame {}: detections and poses differ", ra.index);
    }
    let worst = worst_corner_error(&a, in_place.visp_rbt().unwrap(), "converted");
    assert!(worst <= 0.5, "{worst}");
}
