//! Rendered chessboards calibrate back to the camera that rendered them (issue 6): the renderer,
//! OpenCV's corner finder and its solver against a known camera, distortion included.

use kinesight_camera::Camera;
use kinesight_sim::render::{RenderSettings, Renderer, Scene, Target};
use kinesight_spatial::pose_from_translation_theta_u;
use kinesight_vision::calib::{
    CalibrationOptions, Chessboard, ChessboardOptions, calibrate, find_chessboard,
};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn rendered_chessboards_calibrate_back_to_their_camera() {
    // OpenCV's sample camera: 640x480, k1 -0.27, k2 0.03, k3 0.24 and small tangential terms
    let truth = Camera::load("opencv-samples-left").unwrap();
    let mut renderer = Renderer::new(truth, RenderSettings::default()).unwrap();
    // 10 x 7 squares of 25 mm: 9 x 6 inner corners, as the OpenCV sample board
    let target = Target::chessboard(10, 7, 0.025, 0.025).unwrap();
    let board = Chessboard::new(9, 6, 0.025).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut image = renderer.new_image();
    let (mut object, mut pixels) = (Vec::new(), Vec::new());
    let mut tries = 0;
    while pixels.len() < 15 {
        tries += 1;
        assert!(tries < 60, "the board was found in only {} of {tries} views", pixels.len());
        let tilt = Vector3::new(
            std::f64::consts::PI + rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.4..0.4),
        );
        let t = Vector3::new(
            rng.random_range(-0.06..0.06),
            rng.random_range(-0.04..0.04),
            rng.random_range(0.45..0.7),
        );
        let mut scene = Scene::new(120);
        scene.add(target.clone(), pose_from_translation_theta_u(t, tilt));
        renderer.render(&scene, &mut image).unwrap();
        if let Some(corners) =
            find_chessboard(&image, &board, &ChessboardOptions::default()).unwrap()
        {
            object.push(board.object_points());
            pixels.push(corners);
        }
    }
    let options = CalibrationOptions::default();
    let c = calibrate(&object, &pixels, (640, 480), &options).unwrap();
    let (k, kt) = (c.camera.intrinsics, truth.intrinsics);
    eprintln!(
        "{} views ({tries} rendered): fx {:.3} (true {:.3}), fy {:.3} ({:.3}), cx {:.3} ({:.3}), \
         cy {:.3} ({:.3}), RMS {:.4} px",
        pixels.len(),
        k.fx,
        kt.fx,
        k.fy,
        kt.fy,
        k.cx,
        kt.cx,
        k.cy,
        kt.cy,
        c.rms
    );
    assert!((k.fx / kt.fx - 1.0).abs() < 2e-3, "fx {} vs {}", k.fx, kt.fx);
    assert!((k.fy / kt.fy - 1.0).abs() < 2e-3, "fy {} vs {}", k.fy, kt.fy);
    assert!((k.cx - kt.cx).abs() < 1.0 && (k.cy - kt.cy).abs() < 1.0);
    assert!(c.rms < 0.1, "noise-free renders reproject to {} px", c.rms);
    // (the principal point trades off against the board poses: within 1 px is what 15 views
    // of one board pin down)
}
