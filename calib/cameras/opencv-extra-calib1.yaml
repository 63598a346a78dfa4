%YAML:1.0
---
# Camera opencv-extra-calib1. Source: The reference of OpenCV's calibration test data opencv_extra testdata/cv/cameracalibration/calib1.dat
# (7 views of a 7x5 grid, 640x480): J.-Y. Bouguet's Camera Calibration Toolbox printout at its end,
# fc = [809.94790 806.55964], cc = [361.99611 214.39514], kc = [-0.12821 -0.39441 -0.00435 -0.00732]
# (k3 fixed at 0: flags 14464 = CALIB_FIX_K3..K6). Bouguet's pixel convention (0,0 = centre of the
# top-left pixel) is OpenCV's. Test data: ../shared/testdata/opencv-extra-calib (SOURCE.txt).
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 809.9479, 0., 361.99610999999999, 0., 806.55963999999994,
       214.39514, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.12820999999999999, -0.39440999999999998,
       -0.0043499999999999997, -0.0073200000000000001, 0. ]
