//! Recordings read back from memory: entity paths, one row per frame on both timelines, the
//! values logged (pixels shifted to rerun's convention, robot links at their forward-model
//! poses), no wall-clock timeline, identical data for identical input, and errors naming the bad
//! input.

use std::collections::BTreeMap;

use kinesight_camera::{Camera, Intrinsics};
use kinesight_robot::{JointType, MdhParameters, Robot};
use kinesight_spatial::Pose;
use kinesight_viz::rerun::TimelineName;
use kinesight_viz::rerun::archetypes::LineStrips2D;
use kinesight_viz::rerun::archetypes::{Points2D, Scalars, Transform3D};
use kinesight_viz::rerun::log::Chunk;
use kinesight_viz::{
    Color, MemoryRecording, Recording, RecordingOptions, RobotView, Track2, Track3, VizError,
};
use nalgebra::{Translation3, Vector3};

const FRAMES: usize = 12;
const L1: f64 = 0.4;
const L2: f64 = 0.3;

/// A planar 2R arm: link 2 at x = L1 of link 1, the tool at x = L2 of link 2.
fn two_link_arm() -> Robot {
    Robot::from_mdh(
        "2r",
        &[
            (JointType::Revolute, MdhParameters::new(0.0, 0.0, 0.0, 0.0)),
            (JointType::Revolute, MdhParameters::new(0.0, L1, 0.0, 0.0)),
        ],
    )
    .with_tool(Pose::from_parts(Translation3::new(L2, 0.0, 0.0), Default::default()))
}

fn q_at(k: usize) -> [f64; 2] {
    [0.1 * k as f64, -0.05 * k as f64 + 0.3]
}

/// Logs FRAMES frames of a little run into memory.
fn record(options: &RecordingOptions) -> (Vec<Chunk>, MemoryRecording) {
    let (rec, memory) = Recording::memory(options).unwrap();
    let camera = Camera::pinhole(Intrinsics::new(500.0, 500.0, 320.0, 240.0), 64, 48).unwrap();
    rec.log_world_z_up("world").unwrap();
    rec.log_pinhole("world/camera/image", &camera).unwrap();
    rec.log_series_names("plots/joints/q", &["q_1", "q_2"]).unwrap();
    let mut robot = RobotView::new("world/robot", &two_link_arm());
    robot.log_static(&rec, 0.05).unwrap();
    let mut tracks = Track2::new("world/camera/image/tracks", Color::TRACK);
    let mut path = Track3::new("world/camera_path", Color::PATH);
    let image: Vec<u8> = (0..64 * 48).map(|i| (i % 251) as u8).collect();
    for k in 0..FRAMES {
        rec.set_time(k as u64, 0.04 * k as f64).unwrap();
        rec.log_gray_image("world/camera/image", 64, 48, &image).unwrap();
        let pixels = [(k as f64, 2.0 * k as f64), (10.0, 20.0)];
        rec.log_points2d("world/camera/image/detected", pixels, Color::DETECTED, 3.0).unwrap();
        tracks.push(&pixels);
        tracks.log(&rec).unwrap();
        let q = q_at(k);
        robot.log(&rec, &q).unwrap();
        path.push(&robot.kinematics().world_from_tool);
        path.log(&rec).unwrap();
        rec.log_scalars("plots/joints/q", &q).unwrap();
        rec.log_scalars("plots/error_norm", &[1.0 / (1.0 + k as f64)]).unwrap();
    }
    rec.log_text("events", "converged", "INFO").unwrap();
    let chunks = memory.take_chunks().unwrap();
    rec.finish().unwrap();
    (chunks, memory)
}

/// A chunk's entity path without rerun's leading `/` (the paths are logged without it).
fn entity(c: &Chunk) -> String {
    c.entity_path().to_string().trim_start_matches('/').to_owned()
}

/// Rows per entity: (static rows, temporal rows, frame numbers, sim times in ns).
#[derive(Debug, Default, PartialEq)]
struct Rows {
    statics: usize,
    temporal: usize,
    frames: Vec<i64>,
    times: Vec<i64>,
}

fn rows(chunks: &[Chunk]) -> BTreeMap<String, Rows> {
    let mut out: BTreeMap<String, Rows> = BTreeMap::new();
    for c in chunks {
        let e = out.entry(entity(c)).or_default();
        if c.is_static() {
            e.statics += c.num_rows();
            continue;
        }
        e.temporal += c.num_rows();
        for (name, column) in c.timelines() {
            match name.as_str() {
                "frame" => e.frames.extend_from_slice(column.times_raw()),
                "sim_time" => e.times.extend_from_slice(column.times_raw()),
                other => panic!("unexpected timeline {other} on {}", c.entity_path()),
            }
        }
    }
    for r in out.values_mut() {
        r.frames.sort_unstable();
        r.times.sort_unstable();
    }
    out
}

/// One value per frame of `entity`, read from its temporal chunks with `read` (rows in chunk
/// order), keyed by the frame timeline.
fn by_frame<T>(
    chunks: &[Chunk],
    entity: &str,
    read: impl Fn(&Chunk) -> Vec<T>,
) -> BTreeMap<i64, T> {
    let mut out = BTreeMap::new();
    for c in chunks.iter().filter(|c| !c.is_static() && self::entity(c) == entity) {
        let frames = c.timelines().get(&TimelineName::from("frame")).expect("frame timeline");
        let rows = read(c);
        assert_eq!(rows.len(), c.num_rows(), "{entity}: a value per row");
        for (f, v) in frames.times_raw().iter().zip(rows) {
            assert!(out.insert(*f, v).is_none(), "{entity}: two rows at frame {f}");
        }
    }
    out
}

#[test]
fn every_entity_has_one_row_per_frame_on_both_timelines() {
    let (chunks, _) = record(&RecordingOptions::default());
    let rows = rows(&chunks);
    let frames: Vec<i64> = (0..FRAMES as i64).collect();
    let times: Vec<i64> = (0..FRAMES as i64).map(|k| k * 40_000_000).collect();
    for entity in [
        "world/camera/image",
        "world/camera/image/detected",
        "world/camera/image/tracks",
        "world/robot/link_1",
        "world/robot/link_2",
        "world/robot/tool",
        "world/robot/skeleton",
        "world/camera_path",
        "plots/joints/q",
        "plots/error_norm",
    ] {
        let r = rows.get(entity).unwrap_or_else(|| panic!("{entity} missing: {:?}", rows.keys()));
        assert_eq!(r.temporal, FRAMES, "{entity}");
        assert_eq!(r.frames, frames, "{entity}: frame timeline");
        assert_eq!(r.times, times, "{entity}: sim_time timeline");
    }
    // static: the pinhole (with the image's path), view coordinates, series names, axes
    for entity in ["world", "world/camera/image", "plots/joints/q", "world/robot/base"] {
        assert!(rows[entity].statics >= 1, "{entity} has no static data");
    }
    assert_eq!(rows["events"].temporal, 1);
}

#[test]
fn the_values_come_back_as_logged() {
    let (chunks, _) = record(&RecordingOptions::default());
    // joint positions: f64, exact
    let id = Scalars::descriptor_scalars().component;
    let q = by_frame(&chunks, "plots/joints/q", |c| {
        c.iter_slices::<f64>(id).map(<[f64]>::to_vec).collect()
    });
    for (k, v) in &q {
        assert_eq!(v.as_slice(), q_at(*k as usize), "frame {k}");
    }
    // detected points: half a pixel over (the project's pixel centres are at integers)
    let id = Points2D::descriptor_positions().component;
    let points = by_frame(&chunks, "world/camera/image/detected", |c| {
        c.iter_slices::<[f32; 2]>(id).map(<[[f32; 2]]>::to_vec).collect()
    });
    for (k, p) in &points {
        let k = *k as f32;
        assert_eq!(p, &vec![[k + 0.5, 2.0 * k + 0.5], [10.5, 20.5]]);
    }
    // tracks: two strips, k + 1 points long at frame k
    let id = LineStrips2D::descriptor_strips().component;
    let tracks = by_frame(&chunks, "world/camera/image/tracks", |c| {
        c.iter_slices::<&[[f32; 2]]>(id)
            .map(|strips| strips.iter().map(|s| s.len()).collect::<Vec<_>>())
            .collect()
    });
    for (k, lengths) in &tracks {
        assert_eq!(lengths, &vec![*k as usize + 1; 2], "frame {k}");
    }
}

#[test]
fn robot_links_are_at_their_forward_model_poses() {
    let (chunks, _) = record(&RecordingOptions::default());
    let id = Transform3D::descriptor_translation().component;
    let read = |entity: &str| {
        by_frame(&chunks, entity, |c| c.iter_slices::<[f32; 3]>(id).map(|t| t[0]).collect())
    };
    let (link2, tool) = (read("world/robot/link_2"), read("world/robot/tool"));
    assert_eq!(link2.len(), FRAMES);
    for k in 0..FRAMES {
        let [q1, q2] = q_at(k);
        // the planar 2R arm, analytically
        let elbow = Vector3::new(L1 * q1.cos(), L1 * q1.sin(), 0.0);
        let hand = elbow + Vector3::new(L2 * (q1 + q2).cos(), L2 * (q1 + q2).sin(), 0.0);
        for (got, want) in [(link2[&(k as i64)], elbow), (tool[&(k as i64)], hand)] {
            let got = Vector3::new(f64::from(got[0]), f64::from(got[1]), f64::from(got[2]));
            assert!((got - want).norm() < 1e-6, "frame {k}: {got} vs {want}");
        }
    }
}

#[test]
fn the_skeleton_joins_base_links_and_tool() {
    let mut view = RobotView::new("world/robot", &two_link_arm());
    view.update(&[0.5, -1.0]).unwrap();
    let s = view.skeleton();
    let (c1, s1, c12, s12) = (0.5f64.cos(), 0.5f64.sin(), (-0.5f64).cos(), (-0.5f64).sin());
    let want = [
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [L1 * c1, L1 * s1, 0.0],
        [L1 * c1 + L2 * c12, L1 * s1 + L2 * s12, 0.0],
    ];
    assert_eq!(s.len(), want.len());
    for (got, want) in s.iter().zip(want) {
        for (a, b) in got.iter().zip(want) {
            assert!((f64::from(*a) - b).abs() < 1e-6, "{s:?}");
        }
    }
    assert_eq!(view.link_path(2).unwrap().to_string(), "/world/robot/link_2");
    assert!(view.link_path(0).is_none() && view.link_path(3).is_none());
}

#[test]
fn no_wall_clock_timeline_and_identical_data_for_identical_input() {
    let options = RecordingOptions {
        recording_id: Some("determinism".into()),
        ..RecordingOptions::default()
    };
    let (a, _) = record(&options);
    let (b, _) = record(&options);
    // `rows` panics on any timeline other than frame and sim_time (log_time, log_tick)
    assert_eq!(rows(&a), rows(&b));
    let id = Scalars::descriptor_scalars().component;
    let read = |chunks: &[Chunk]| {
        by_frame(chunks, "plots/error_norm", |c| {
            c.iter_slices::<f64>(id).map(<[f64]>::to_vec).collect()
        })
    };
    assert_eq!(read(&a), read(&b));
}

#[test]
fn bad_input_is_refused_by_name() {
    let (rec, _memory) = Recording::memory(&RecordingOptions::default()).unwrap();
    let err = rec.log_gray_image("img", 4, 4, &[0; 15]).unwrap_err();
    assert!(matches!(err, VizError::Input { what: "image", .. }), "{err}");
    assert!(err.to_string().contains("15 bytes for 4x4"), "{err}");
    let err = rec.log_scalars("plots/x", &[1.0, f64::NAN]).unwrap_err();
    assert!(err.to_string().contains("plots/x") && err.to_string().contains("NaN"), "{err}");
    let err = rec.set_time(0, -1.0).unwrap_err();
    assert!(err.to_string().contains("simulation time"), "{err}");
    let nan_pose = Pose::from_parts(Translation3::new(f64::NAN, 0.0, 0.0), Default::default());
    assert!(rec.log_pose("p", &nan_pose).unwrap_err().to_string().contains("pose"));
    let mut view = RobotView::new("world/robot", &two_link_arm());
    let err = view.log(&rec, &[0.1, 0.2, 0.3]).unwrap_err();
    assert!(matches!(err, VizError::Robot(_)), "{err}");
    // neither a file nor a viewer
    let err = Recording::open(&RecordingOptions::default()).unwrap_err();
    assert!(err.to_string().contains("neither"), "{err}");
    let err = Recording::open(&RecordingOptions {
        rrd: Some("/nonexistent-kinesight-dir/x.rrd".into()),
        ..RecordingOptions::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("/nonexistent-kinesight-dir"), "{err}");
    let err = Recording::open(&RecordingOptions {
        viewer: Some(kinesight_viz::Viewer::Connect("http://localhost:9876".into())),
        ..RecordingOptions::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("http://localhost:9876"), "{err}");
    let err = Recording::memory(&RecordingOptions {
        application_id: String::new(),
        ..RecordingOptions::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("application id"), "{err}");
}
