%YAML:1.0
---
# Camera euroc-mh01-cam0. Source: EuRoC MAV dataset (ETH Zurich ASL), cam0 (MT9V034, 752x480), mav0/cam0/sensor.yaml:
# intrinsics [fu, fv, cu, cv] = [458.654, 457.296, 367.215, 248.375], distortion_model
# radial-tangential, distortion_coefficients [k1, k2, p1, p2] = [-0.28340811, 0.07395907,
# 0.00019359, 1.76187114e-05]. The intrinsics are quoted in ../shared/testdata/kornia-euroc-mh01-pair/
# SOURCE.txt (frames of MH_01_easy); its distortion, marked there as quoted from memory, was checked
# against several public copies of that sensor.yaml (identical digits). Dataset license uncertain
# (see SOURCE.txt); these numbers are the published calibration.
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 752
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 458.654, 0., 367.21499999999997, 0., 457.29599999999999,
       248.375, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.28340810999999999, 0.073959070000000002,
       0.00019358999999999999, 1.7618711400000001e-05, 0. ]
