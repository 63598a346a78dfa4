//! Bad input: a missing or corrupt frame is reported by name and skipped while the run goes on;
//! a dataset without a camera file is refused, saying what is missing; malformed `frames.csv`
//! rows are refused with the file, the line and the column.

use crate::common;

use std::path::Path;

use kinesight_dataset::{
    Dataset, DatasetError, DatasetWriter, FrameRow, ReplayConfig, ReplayEvent, WriterOptions,
    replay,
};

const W: usize = 40;
const H: usize = 30;

/// A dataset of `n` noise frames with 2 joint columns.
fn record(dir: &Path, n: usize) {
    let camera = common::small_camera(W as u32, H as u32);
    let options = WriterOptions { joints: 2, ..Default::default() };
    let mut w = DatasetWriter::create(dir, &camera, options).unwrap();
    for k in 0..n {
        let q = [0.1 * k as f64, -0.2];
        w.write_frame(
            &common::noise_image(W, H, k as u64),
            &FrameRow::at(k as f64).with_joints(&q),
        )
        .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn missing_and_corrupt_frames_are_skipped_by_name() {
    let tmp = common::scratch();
    record(tmp.path(), 6);
    let frames = tmp.path().join("frames");
    // 1: garbage with a PNG signature; 2: deleted; 3: a truncated PNG; 4: another size
    std::fs::write(frames.join("000001.png"), b"\x89PNG\r\n\x1a\nnot really").unwrap();
    std::fs::remove_file(frames.join("000002.png")).unwrap();
    let good = std::fs::read(frames.join("000003.png")).unwrap();
    std::fs::write(frames.join("000003.png"), &good[..good.len() / 2]).unwrap();
    std::fs::copy(frames.join("000000.png"), tmp.path().join("keep.png")).unwrap();
    let mut other = DatasetWriter::create(
        tmp.path().join("other"),
        &common::small_camera(W as u32 + 2, H as u32),
        WriterOptions::default(),
    )
    .unwrap();
    other.write_frame(&common::noise_image(W + 2, H, 9), &FrameRow::at(0.0)).unwrap();
    std::fs::copy(tmp.path().join("other/frames/000000.png"), frames.join("000004.png")).unwrap();

    let ds = Dataset::open(tmp.path()).unwrap();
    assert_eq!(ds.len(), 6, "frames are checked when loaded, not when opened");
    let mut events = Vec::new();
    let summary = replay(&ds, ReplayConfig::default(), |p, ev| match ev {
        ReplayEvent::Frame(r) => events.push((p.done, format!("ok {}", r.index))),
        ReplayEvent::Skipped(s) => events.push((p.done, format!("skip {}: {}", s.index, s.error))),
    })
    .unwrap();
    for e in &events {
        eprintln!("{} {}", e.0, e.1);
    }
    assert_eq!(events.iter().map(|e| e.0).collect::<Vec<_>>(), vec![1, 2, 3, 4, 5, 6]);
    assert_eq!(events[0].1, "ok 0");
    assert_eq!(events[5].1, "ok 5", "the run goes on after bad frames");
    assert_eq!((summary.frames, summary.processed, summary.skipped.len()), (6, 2, 4));
    let reasons: Vec<String> = summary.skipped.iter().map(|s| s.error.to_string()).collect();
    assert!(reasons[0].contains("frames/000001.png") && reasons[0].contains("cannot decode"));
    assert!(reasons[1].contains("frames/000002.png") && reasons[1].contains("missing"));
    assert!(reasons[2].contains("frames/000003.png") && reasons[2].contains("cannot decode"));
    assert!(reasons[3].contains("frames/000004.png") && reasons[3].contains("42x30"));
    assert!(matches!(summary.skipped[1].error, DatasetError::MissingFrame { index: 2, .. }));
    assert_eq!(summary.skipped.iter().map(|s| s.index).collect::<Vec<_>>(), vec![1, 2, 3, 4]);
    // noise has no tags: a detection rate of 0 over the 2 frames processed
    assert_eq!(summary.detection_rate(), Some(0.0));
    let text = summary.to_string();
    assert!(text.contains("4 skipped") && text.contains("frames/000002.png"), "{text}");
    let json = summary.to_json();
    assert_eq!(json["skipped"].as_array().unwrap().len(), 4);
    assert_eq!(json["skipped"][1]["file"], "frames/000002.png");
    // direct access names the file too, and a position past the end is an error
    assert!(ds.load_frame(2).unwrap_err().to_string().contains("000002.png"));
    assert!(ds.load_frame(6).unwrap_err().to_string().contains("position"));
}

#[test]
fn dataset_without_camera_file_is_refused() {
    let tmp = common::scratch();
    record(tmp.path(), 2);
    std::fs::remove_file(tmp.path().join("camera.yaml")).unwrap();
    let err = Dataset::open(tmp.path()).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(err, DatasetError::MissingCamera { .. }));
    assert!(msg.contains("no camera file") && msg.contains("camera.yaml"), "{msg}");

    // a camera file that is not one names the file and the field
    std::fs::write(tmp.path().join("camera.yaml"), "image_width: 40\nimage_height: 30\n").unwrap();
    let msg = Dataset::open(tmp.path()).unwrap_err().to_string();
    assert!(msg.contains("camera.yaml") && msg.contains("camera_matrix"), "{msg}");

    // the ViSP layout without its cam.json
    let visp = tmp.path().join("visp");
    std::fs::create_dir(&visp).unwrap();
    std::fs::copy(tmp.path().join("frames/000000.png"), visp.join("color_image_0000.png")).unwrap();
    std::fs::write(visp.join("apriltag_data.json"), "{}").unwrap();
    let msg = Dataset::open(&visp).unwrap_err().to_string();
    assert!(msg.contains("no camera file") && msg.contains("cam.json"), "{msg}");
    // a cam.json without a field names it
    std::fs::write(visp.join("cam.json"), r#"{"w": 40, "h": 30, "px": 300, "py": 300, "u0": 20}"#)
        .unwrap();
    let msg = Dataset::open(&visp).unwrap_err().to_string();
    assert!(msg.contains("cam.json") && msg.contains("`v0`"), "{msg}");
}

/// Each malformed `frames.csv` is refused with the file, the line and the column.
#[test]
fn bad_csv_rows_name_the_line_and_column() {
    let tmp = common::scratch();
    record(tmp.path(), 3);
    let csv = tmp.path().join("frames.csv");
    let original = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = original.lines().collect();
    assert_eq!(lines.len(), 5, "comment, header, 3 rows");
    // (line to replace (1-based), its new text, words the error must contain)
    let p = "frames/000001.png";
    let cases: Vec<(usize, String, Vec<&str>)> = vec![
        (4, format!("1,1.0,{p},,,,,,,0.1"), vec!["10 columns", "11"]),
        (4, format!("1,abc,{p},,,,,,,0.1,-0.2"), vec!["`timestamp`", "`abc`"]),
        (4, format!("one,1.0,{p},,,,,,,0.1,-0.2"), vec!["`index`"]),
        (4, format!("0,1.0,{p},,,,,,,0.1,-0.2"), vec!["`index`", "increase"]),
        (5, "2,0.5,frames/000002.png,,,,,,,0.2,-0.2".into(), vec!["`timestamp`", "earlier"]),
        (4, format!("1,1.0,{p},0.1,0.2,0.3,,,,0.1,-0.2"), vec!["`cMo_tux`", "all or none"]),
        (4, format!("1,1.0,{p},,,,,,,NaN,-0.2"), vec!["`q1`", "not finite"]),
        (4, format!("1,1.0,{p},,,,,,,0.1,"), vec!["`q2`", "all or none"]),
        (4, "1,1.0,../outside.png,,,,,,,0.1,-0.2".into(), vec!["`file`", ".."]),
        (4, "1,1.0,,,,,,,,0.1,-0.2".into(), vec!["`file`", "empty"]),
        (2, "index,time,file".into(), vec!["header", "`timestamp`"]),
        (2, lines[1].replace("q2", "q3"), vec!["header", "`q2`"]),
        (1, "# kinesight dataset format 3".into(), vec!["version 3"]),
        (2, format!("{},qd_cmd1,qd_cmd2", lines[1]), vec!["command columns", "version 2"]),
    ];
    for (line, text, words) in cases {
        let mut edited: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
        edited[line - 1] = text.clone();
        std::fs::write(&csv, edited.join("\n") + "\n").unwrap();
        let err = Dataset::open(tmp.path()).unwrap_err();
        let msg = err.to_string();
        let DatasetError::Csv { line: got, .. } = err else { panic!("{text:?}: {msg}") };
        assert_eq!(got, line, "{text:?}: {msg}");
        assert!(msg.contains("frames.csv") && msg.contains(&format!("line {line}:")), "{msg}");
        for w in words {
            assert!(msg.contains(w), "{text:?}: `{w}` not in: {msg}");
        }
    }
    // no header at all
    std::fs::write(&csv, "# only a comment\n").unwrap();
    assert!(Dataset::open(tmp.path()).unwrap_err().to_string().contains("no header"));
    // comments, blank lines and CRLF line ends are fine
    let crlf = original.replace('\n', "\r\n").replacen("\r\n", "\r\n# a note\r\n\r\n", 1);
    std::fs::write(&csv, crlf).unwrap();
    let ds = Dataset::open(tmp.path()).unwrap();
    assert_eq!(ds.len(), 3);
    assert_eq!(ds.frames()[2].line, 7);
    assert_eq!(ds.frames()[1].joints.as_deref(), Some(&[0.1, -0.2][..]));
}

#[test]
fn other_bad_paths_and_settings() {
    let tmp = common::scratch();
    let video = tmp.path().join("run.mp4");
    std::fs::write(&video, b"\0\0\0\x18ftypmp42").unwrap();
    let err = Dataset::open(&video).unwrap_err();
    assert!(matches!(err, DatasetError::VideoUnsupported { .. }), "{err}");
    assert!(err.to_string().contains("run.mp4"));
    let msg = Dataset::open(tmp.path().join("absent")).unwrap_err().to_string();
    assert!(msg.contains("absent") && msg.contains("no such folder"), "{msg}");
    let msg = Dataset::open(tmp.path()).unwrap_err().to_string();
    assert!(msg.contains("frames.csv"), "{msg}");
    record(&tmp.path().join("ds"), 1);
    let ds = Dataset::open(tmp.path().join("ds")).unwrap();
    for bad in [0.0, -0.1, f64::NAN] {
        let config = ReplayConfig { tag_size: Some(bad), ..ReplayConfig::default() };
        let msg = replay(&ds, config, |_, _| {}).unwrap_err().to_string();
        assert!(msg.contains("tag_size"), "{msg}");
    }
    let config = ReplayConfig {
        detector: kinesight_vision::DetectorConfig { families: vec![], ..Default::default() },
        ..ReplayConfig::default()
    };
    let msg = replay(&ds, config, |_, _| {}).unwrap_err().to_string();
    assert!(msg.contains("families"), "{msg}");
}
