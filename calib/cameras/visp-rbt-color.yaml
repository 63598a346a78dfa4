%YAML:1.0
---
# Camera visp-rbt-color. Source: ViSP's RGB-D AprilTag-grid sequence visp-images rbt/sequence (color_image_*.png, 640x480),
# color camera of camera.xml (the same values as cam.json): px = 607.178466796875
# py = 607.2342529296875 u0 = 321.39129638671875 v0 = 241.91822814941406, no distortion.
# Test data: ../shared/testdata/visp-images-rbt-apriltag-seq (SOURCE.txt).
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 607.178466796875, 0., 321.39129638671875, 0.,
       607.2342529296875, 241.91822814941406, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
