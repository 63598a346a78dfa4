%YAML:1.0
---
# Camera visp-circles. Source: ViSP's circles-grid calibration images apps/calibration/intrinsic/data-circles/circles-01..05.jpg
# (320x240, 6x6 circles, 0.034 m), ViSP's result with distortion from
# doc/tutorial/calibration/tutorial-calibration-intrinsic.dox: px = 272.3968612 py = 268.6672142
# u0 = 163.1810262 v0 = 112.9659689 kud = 0.03120756464 kdu = -0.03087352596 (OpenCV k1 = kud).
# Test data: ../shared/testdata/visp-calibration-handeye (SOURCE.txt, part 3).
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 272.39686119999999, 0., 163.18102619999999, 0.,
       268.66721419999999, 112.96596889999999, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0.031207564640000001, 0., 0., 0., 0. ]
