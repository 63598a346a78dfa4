%YAML:1.0
---
# Camera visp-franka-handeye. Source: ViSP's hand-eye calibration data (Franka Panda, eye-in-hand and eye-to-hand,
# franka_image-1..8.png): apps/calibration/hand-eye/data-eye-in-hand/franka_camera.xml (same file
# in data-eye-to-hand/): px = 607.5931396484375 py = 607.574951171875 u0 = 323.46282958984375
# v0 = 243.25529479980469, kud = kdu = 0 (no distortion), 640x480.
# Test data: ../shared/testdata/visp-calibration-handeye (SOURCE.txt, parts 1 and 2).
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 607.5931396484375, 0., 323.46282958984375, 0.,
       607.574951171875, 243.25529479980469, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
