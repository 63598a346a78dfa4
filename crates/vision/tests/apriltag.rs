//! AprilTag detection on real and synthetic images with ground truth (../shared/testdata).

use crate::common;

use std::path::Path;

use kinesight_vision::{
    Backend, DetectorConfig, GrayImage, JpegDecoder, KorniaTagDetector, TagDetection, TagDetector,
    TagFamily, load_gray, load_gray_with, new_detector,
};
use nalgebra::Point2;

use common::{floats, max_corner_diff};

/// One reference detection: id and corners in the C library's pixel convention.
#[derive(Debug, Clone)]
struct Reference {
    id: u32,
    corners: [Point2<f64>; 4],
}

/// apriltag-test-data `.txt`: `<id>, (x0 y0), (x1 y1), (x2 y2), (x3 y3)` per line.
fn read_apriltag_reference(path: &Path) -> Vec<Reference> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f = floats(l);
            assert_eq!(f.len(), 9, "bad reference line {l:?}");
            Reference {
                id: f[0] as u32,
                corners: std::array::from_fn(|k| Point2::new(f[1 + 2 * k], f[2 + 2 * k])),
            }
        })
        .collect()
}

/// visp-images-apriltag `corners_<family>.txt`: an id line, then 4 lines `x y` (u, v).
fn read_visp_benchmark_corners(path: &Path) -> Vec<Reference> {
    let text = std::fs::read_to_string(path).unwrap();
    let rows: Vec<Vec<f64>> = text.lines().map(floats).filter(|r| !r.is_empty()).collect();
    rows.chunks(5)
        .map(|c| {
            assert_eq!(c[0].len(), 1, "id line expected in {}", path.display());
            Reference {
                id: c[0][0] as u32,
                corners: std::array::from_fn(|k| Point2::new(c[1 + k][0], c[1 + k][1])),
            }
        })
        .collect()
}

/// visp-images-apriltag `ground_truth_detection.txt`: `36h11_id:_N`, then 4 lines `v u`
/// (ROW first), converted here to (u, v).
fn read_visp_ground_truth_detection(path: &Path) -> Vec<Reference> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = Vec::new();
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    while let Some(head) = lines.next() {
        let id: u32 = head.rsplit('_').next().unwrap().trim().parse().unwrap();
        let corners = std::array::from_fn(|_| {
            let f = floats(lines.next().unwrap());
            Point2::new(f[1], f[0])
        });
        out.push(Reference { id, corners });
    }
    out
}

/// For each reference, the detection with its id whose corners (C convention) are closest;
/// returns the corner differences (None: not detected).
fn match_references(refs: &[Reference], dets: &[TagDetection]) -> Vec<Option<f64>> {
    refs.iter()
        .map(|r| {
            dets.iter()
                .filter(|d| d.id == r.id)
                .map(|d| max_corner_diff(&d.corners_c_convention(), &r.corners))
                .min_by(f64::total_cmp)
        })
        .collect()
}

fn config(family: TagFamily, decimation: f32, refine_edges: bool) -> DetectorConfig {
    DetectorConfig { decimation, refine_edges, ..DetectorConfig::for_family(family) }
}

/// The apriltag-imgs tag scaled up by `k` (float), area-sampled (8x8 per pixel) and shifted by
/// `(ox, oy)` on a white background of `n x n` pixels; OpenCV convention: output pixel `u`
/// covers `[u - 1/2, u + 1/2]`, so tag cell `c` covers `[ox + c k, ox + (c + 1) k]`.
fn render_tag(src: &GrayImage, k: f64, ox: f64, oy: f64, n: usize) -> GrayImage {
    let ss = 8;
    let mut img = GrayImage::filled(n, n, 255);
    for v in 0..n {
        for u in 0..n {
            let mut acc = 0.0;
            for a in 0..ss {
                for b in 0..ss {
                    let x = u as f64 - 0.5 + (b as f64 + 0.5) / ss as f64;
                    let y = v as f64 - 0.5 + (a as f64 + 0.5) / ss as f64;
                    let (cx, cy) = (((x - ox) / k).floor(), ((y - oy) / k).floor());
                    acc += if cx >= 0.0 && cy >= 0.0 {
                        src.get(cx as usize, cy as usize).unwrap_or(255) as f64
                    } else {
                        255.0
                    };
                }
            }
            img.as_mut_slice()[v * n + u] = (acc / (ss * ss) as f64).round() as u8;
        }
    }
    img
}

/// Synthetic tags with exact corners: ids exact, corners within 0.5 px, and no pixel-convention
/// bias: the mean signed corner error is below 0.15 px (it would be about +0.45 px without the
/// -0.5 px conversion of both backends to OpenCV's convention). Also checks the corner order:
/// corner 0 is the bottom-left of the upright tag, then counter-clockwise on screen.
#[test]
fn synthetic_tags_have_exact_ids_corner_order_and_convention() {
    let dir = require_testdata!("apriltag-imgs");
    for (family, sub, prefix, width) in [
        (TagFamily::Tag36h11, "tag36h11", "tag36_11_", 10usize),
        (TagFamily::Tag16h5, "tag16h5", "tag16_05_", 8),
    ] {
        for backend in [Backend::C, Backend::Kornia] {
            for decimation in [1.0, 2.0] {
                let mut det = new_detector(backend, config(family, decimation, true)).unwrap();
                let (mut sum, mut count, mut worst, mut found) = (0.0, 0, 0.0f64, 0);
                let ids = [0u32, 1, 5, 17, 29];
                let placements = [
                    (6.3, 20.0, 20.0),
                    (9.0, 20.3, 20.7),
                    (11.7, 20.55, 21.1),
                    (15.0, 19.8, 20.25),
                ];
                for &id in &ids {
                    let src =
                        load_gray(dir.join(sub).join(format!("{prefix}{id:05}.png"))).unwrap();
                    assert_eq!(src.width(), width);
                    for &(k, ox, oy) in &placements {
                        let n = (width as f64 * k + 40.0) as usize;
                        let img = render_tag(&src, k, ox, oy, n);
                        let dets = det.detect(&img).unwrap();
                        let Some(d) = dets.iter().find(|d| d.id == id && d.family == family) else {
                            continue;
                        };
                        found += 1;
                        // outer black square: cells 1 .. width-1
                        let (lo_x, hi_x) = (ox + k, ox + (width - 1) as f64 * k);
                        let (lo_y, hi_y) = (oy + k, oy + (width - 1) as f64 * k);
                        let exact = [
                            Point2::new(lo_x, hi_y),
                            Point2::new(hi_x, hi_y),
                            Point2::new(hi_x, lo_y),
                            Point2::new(lo_x, lo_y),
                        ];
                        for (p, e) in d.corners.iter().zip(&exact) {
                            sum += (p.x - e.x) + (p.y - e.y);
                            count += 2;
                            worst = worst.max((p.x - e.x).abs()).max((p.y - e.y).abs());
                        }
                    }
                }
                let mean = sum / count.max(1) as f64;
                eprintln!(
                    "{family} {backend} decimation {decimation}: found {found}/{} mean signed corner \
                     error {mean:+.3} px, worst {worst:.3} px",
                    ids.len() * placements.len()
                );
                assert_eq!(found, ids.len() * placements.len(), "{family} {backend}: missed tags");
                assert!(worst < 0.5, "{family} {backend}: corner error {worst} px");
                assert!(mean.abs() < 0.15, "{family} {backend}: corner bias {mean} px");
            }
        }
    }
}

/// The upstream AprilTag test (test/test_detection.c): with quad_decimate 1, quad_sigma 0 and
/// no edge refinement, on the images decoded by the library's own JPEG decoder (as upstream),
/// the C backend reproduces the reference detections to 0.1 px. (With zune-jpeg, which differs
/// by one gray level on 2% of the pixels, one of the 47 tags moves by 0.14 px.)
#[test]
fn c_backend_reproduces_apriltag_test_data() {
    let dir = require_testdata!("apriltag-test-data");
    let mut det = new_detector(Backend::C, config(TagFamily::Tag36h11, 1.0, false)).unwrap();
    let mut worst = 0.0f64;
    let mut total = 0;
    for stem in ["33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c"]
    {
        let img = load_gray_with(dir.join(format!("{stem}.jpg")), JpegDecoder::AprilTag).unwrap();
        // the two decoders agree to one gray level
        let zune = load_gray(dir.join(format!("{stem}.jpg"))).unwrap();
        assert_eq!((zune.width(), zune.height()), (img.width(), img.height()));
        let maxdiff = zune.as_slice().iter().zip(img.as_slice()).map(|(a, b)| a.abs_diff(*b)).max();
        assert!(maxdiff <= Some(1), "{stem}: decoders differ by {maxdiff:?}");
        let refs = read_apriltag_reference(&dir.join(format!("{stem}.txt")));
        let dets = det.detect(&img).unwrap();
        let matched = match_references(&refs, &dets);
        for (r, m) in refs.iter().zip(&matched) {
            let m = m.unwrap_or_else(|| panic!("{stem}: tag {} not detected", r.id));
            worst = worst.max(m);
        }
        eprintln!("{stem}: {} references, {} detections", refs.len(), dets.len());
        assert_eq!(dets.len(), refs.len(), "{stem}: extra detections");
        total += refs.len();
    }
    eprintln!(
        "C backend on apriltag-test-data: {total} tags, worst corner difference {worst:.4} px"
    );
    assert!(worst <= 0.1, "worst corner difference {worst} px > 0.1 px");
}

/// kornia-apriltag on the same images: the tags it finds are within 1 px of the C library's
/// reference corners; its recall (reference tags found within 1 px / reference tags) is
/// reported for the upstream test's settings and for kornia's defaults, and must stay at or above
/// 40% for the upstream settings (measured: 47%; kornia's own parity test passes on synthetic
/// images, these are real photos with small, blurred tags).
#[test]
fn kornia_backend_on_apriltag_test_data() {
    let dir = require_testdata!("apriltag-test-data");
    let settings = [
        ("upstream test settings (decimation 1, no edge refinement)", 1.0, false, None),
        ("decimation 1, edge refinement", 1.0, true, None),
        ("decimation 1, edge refinement, threshold_split 0.5", 1.0, true, Some(0.5)),
        ("kornia defaults (decimation 2, edge refinement)", 2.0, true, None),
    ];
    for (k, (name, decimation, refine, split)) in settings.into_iter().enumerate() {
        let mut det =
            KorniaTagDetector::new(config(TagFamily::Tag36h11, decimation, refine)).unwrap();
        if let Some(split) = split {
            det.decode_config_mut().threshold_split = split;
        }
        let (mut found, mut total, mut worst) = (0, 0, 0.0f64);
        for stem in
            ["33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c"]
        {
            let img =
                load_gray_with(dir.join(format!("{stem}.jpg")), JpegDecoder::AprilTag).unwrap();
            let refs = read_apriltag_reference(&dir.join(format!("{stem}.txt")));
            let dets = det.detect(&img).unwrap();
            let matched = match_references(&refs, &dets);
            for m in matched.iter().flatten().filter(|&&m| m <= 1.0) {
                found += 1;
                worst = worst.max(*m);
            }
            total += refs.len();
        }
        let recall = found as f64 / total as f64;
        eprintln!(
            "kornia, {name}: recall {found}/{total} = {recall:.2}, worst matched corner {worst:.3} px"
        );
        if k == 0 {
            assert!(recall >= 0.4, "kornia recall {recall}");
        }
    }
}

const BENCHMARK_FAMILIES: [(&str, TagFamily); 8] = [
    ("tag16_05", TagFamily::Tag16h5),
    ("tag21_07", TagFamily::TagCircle21h7),
    ("tag25_09", TagFamily::Tag25h9),
    ("tag36_11", TagFamily::Tag36h11),
    ("tag41_12", TagFamily::TagStandard41h12),
    ("tag48_12", TagFamily::TagCustom48h12),
    ("tag49_12", TagFamily::TagCircle49h12),
    ("tag52_13", TagFamily::TagStandard52h13),
];

/// ViSP's AprilTag benchmark (catchAprilTag.cpp): 8 families, 5 tags each; ids 0..4 exact and
/// corners within 0.5 px of the reference, for both backends.
#[test]
fn visp_benchmark_ids_and_corners() {
    let dir = require_testdata!("visp-images-apriltag");
    let bench = dir.join("AprilTag/benchmark/640x480");
    for backend in [Backend::C, Backend::Kornia] {
        for (stem, family) in BENCHMARK_FAMILIES {
            let img = load_gray(bench.join(format!("{stem}_640x480.png"))).unwrap();
            let refs = read_visp_benchmark_corners(&bench.join(format!("corners_{stem}.txt")));
            assert_eq!(refs.len(), 5);
            let mut det = new_detector(backend, config(family, 1.0, true)).unwrap();
            let dets = det.detect(&img).unwrap();
            let mut ids: Vec<u32> = dets.iter().map(|d| d.id).collect();
            ids.sort();
            let matched = match_references(&refs, &dets);
            let worst = matched.iter().map(|m| m.unwrap_or(f64::INFINITY)).fold(0.0, f64::max);
            eprintln!("{backend} {family}: ids {ids:?}, worst corner difference {worst:.3} px");
            assert_eq!(ids, vec![0, 1, 2, 3, 4], "{backend} {family}");
            assert!(worst <= 0.5, "{backend} {family}: corner difference {worst} px");
        }
    }
}

/// ViSP's AprilTag regression image (12 tags 36h11, ids 8..19, real photo): corners within
/// 0.5 px of ground_truth_detection.txt (stored as (row, col)), for both backends.
#[test]
fn visp_apriltag_png_corners() {
    let dir = require_testdata!("visp-images-apriltag");
    let img = load_gray(dir.join("AprilTag/AprilTag.png")).unwrap();
    let refs = read_visp_ground_truth_detection(&dir.join("AprilTag/ground_truth_detection.txt"));
    assert_eq!(refs.len(), 12);
    for backend in [Backend::C, Backend::Kornia] {
        let mut det = new_detector(backend, config(TagFamily::Tag36h11, 1.0, true)).unwrap();
        let dets = det.detect(&img).unwrap();
        let matched = match_references(&refs, &dets);
        let worst = matched.iter().map(|m| m.unwrap_or(f64::INFINITY)).fold(0.0, f64::max);
        eprintln!(
            "{backend} AprilTag.png: {} detections, worst corner difference {worst:.3} px",
            dets.len()
        );
        assert_eq!(dets.len(), 12, "{backend}");
        assert!(worst <= 0.5, "{backend}: corner difference {worst} px");
    }
}

/// Bad input: unreadable and undecodable files are errors that name the file; unsupported
/// settings are refused with the setting's name.
#[test]
fn bad_input_is_an_error() {
    let err = load_gray("/nonexistent/image.png").unwrap_err();
    assert!(err.to_string().contains("/nonexistent/image.png"), "{err}");
    let tmp = std::env::temp_dir().join("kinesight-vision-not-an-image.png");
    std::fs::write(&tmp, b"\x89PNG\r\n\x1a\ngarbage").unwrap();
    assert!(load_gray(&tmp).unwrap_err().to_string().contains("cannot decode"));
    std::fs::write(&tmp, b"GIF89a").unwrap();
    assert!(load_gray(&tmp).is_err());
    let _ = std::fs::remove_file(&tmp);
    assert!(GrayImage::new(3, 3, vec![0; 8]).is_err());

    let c36h10 = new_detector(Backend::C, DetectorConfig::for_family(TagFamily::Tag36h10));
    assert!(c36h10.unwrap_err().to_string().contains("tag36h10"));
    let empty = new_detector(Backend::C, DetectorConfig { families: vec![], ..Default::default() });
    assert!(empty.unwrap_err().to_string().contains("families"));
    let blur = DetectorConfig { blur_sigma: 0.8, ..Default::default() };
    assert!(new_detector(Backend::Kornia, blur).unwrap_err().to_string().contains("blur_sigma"));
    let frac = DetectorConfig { decimation: 1.5, ..Default::default() };
    assert!(new_detector(Backend::Kornia, frac.clone()).is_err());
    assert!(new_detector(Backend::C, frac).is_ok());
    let zero = DetectorConfig { decimation: 0.0, ..Default::default() };
    assert!(new_detector(Backend::C, zero).unwrap_err().to_string().contains("decimation"));
    // empty and tiny images detect nothing
    for backend in [Backend::C, Backend::Kornia] {
        let mut d = new_detector(backend, DetectorConfig::default()).unwrap();
        assert!(d.detect(&GrayImage::filled(0, 0, 0)).unwrap().is_empty());
        for (w, h) in [(5, 3), (1, 1), (3, 30), (30, 3), (16, 4), (17, 17)] {
            assert!(
                d.detect(&GrayImage::filled(w, h, 128)).unwrap().is_empty(),
                "{backend} {w}x{h}"
            );
        }
    }
}

/// The hamming and decision-margin filters drop detections; several families at once are told
/// apart.
#[test]
fn filters_and_multiple_families() {
    let dir = require_testdata!("visp-images-apriltag");
    let img = load_gray(dir.join("AprilTag/AprilTag.png")).unwrap();
    for backend in [Backend::C, Backend::Kornia] {
        let all = DetectorConfig {
            families: vec![TagFamily::Tag36h11, TagFamily::Tag25h9],
            decimation: 1.0,
            ..Default::default()
        };
        let dets = new_detector(backend, all.clone()).unwrap().detect(&img).unwrap();
        assert_eq!(
            dets.iter().filter(|d| d.family == TagFamily::Tag36h11).count(),
            12,
            "{backend}"
        );
        let margin = dets.iter().map(|d| d.decision_margin).fold(f32::INFINITY, f32::min);
        let strict = DetectorConfig { min_decision_margin: margin + 1e-3, ..all.clone() };
        let fewer = new_detector(backend, strict).unwrap().detect(&img).unwrap();
        assert!(fewer.len() < dets.len(), "{backend}: margin filter");
        assert!(fewer.iter().all(|d| d.decision_margin > margin));
        // more threads, same detections
        let threaded = DetectorConfig { threads: 2, ..all.clone() };
        let again = new_detector(backend, threaded).unwrap().detect(&img).unwrap();
        assert_eq!(again, dets, "{backend}: threads change the result");
    }
}
