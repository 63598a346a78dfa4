%YAML:1.0
---
# Camera visp-castle-simu. Source: ViSP's synthetic castle sequence visp-images mbt-depth/Castle-simu (640x480 renders), camera of
# Config/chateau.xml: px = py = 700, u0 = 320, v0 = 240, no distortion.
# Test data: ../shared/testdata/visp-images-castle-simu (SOURCE.txt).
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 700., 0., 320., 0., 700., 240., 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
