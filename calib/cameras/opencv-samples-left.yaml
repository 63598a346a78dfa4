%YAML:1.0
---
# Camera opencv-samples-left. Source: OpenCV samples/data/left01..left14.jpg (13 views, 9x6 chessboard, 0.025 m squares),
# the reference single-camera calibration shipped with them: left_intrinsics.yml of OpenCV 4.6.0
# samples/data (flags = CALIB_FIX_ASPECT_RATIO, avg reprojection error 0.3926 px), copied verbatim.
# Test data: ../shared/testdata/opencv-samples-calib (SOURCE.txt). License: Apache-2.0 (OpenCV).
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 535.91573396163199, 0., 342.28315473308373, 0.,
       535.91573396163199, 235.57082909788173, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.26637260909660682, -0.038588898922304653,
       0.0017831947042852964, -0.00028122100441115472,
       0.23839153080878486 ]
