%YAML:1.0
---
# Camera opencv-samples-left-visp. Source: ViSP's calibration of the same 13 OpenCV left*.jpg images (ViSP ships them as
# apps/calibration/intrinsic/data-chessboard/chessboard-01..13.jpg), from the program output in ViSP's
# doc/tutorial/calibration/tutorial-calibration-intrinsic.dox (lagadic/visp efb30f05):
# px = 536.9842688 py = 537.4209873 u0 = 344.1106726 v0 = 235.1740228 kud = -0.2672795402
# kdu = 0.3081199235, global reprojection error 0.434 px. ViSP's undistorted-to-distorted model
# u = u0 + px x (1 + kud r^2) is OpenCV's with k1 = kud and k2 = p1 = p2 = k3 = 0; kdu (ViSP's
# approximate inverse) has no counterpart: undistortion here is exact. Caveat: with k1 alone,
# r -> r (1 + k1 r^2) folds at r = 1.117 (distorted radius 0.745), so the 896 pixels of the image
# corners beyond it (0.3%) have no ray under this model; unproject reports OutsideValidRegion there.
# Test data: ../shared/testdata/visp-calibration-handeye/doc-excerpts/intrinsic-reference-output.txt.
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 536.9842688, 0., 344.11067259999999, 0., 537.42098729999998,
       235.17402279999999, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.2672795402, 0., 0., 0., 0. ]
