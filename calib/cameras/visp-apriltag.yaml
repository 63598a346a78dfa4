%YAML:1.0
---
# Camera visp-apriltag. Source: ViSP's real AprilTag image visp-images AprilTag/AprilTag.png (12 tags 36h11, 0.053 m), camera of
# ViSP's test modules/detection/test/apriltag-with-dataset/catchAprilTag.cpp: px = 615.1674805
# py = 615.1675415 u0 = 312.1889954 v0 = 243.4373779, no distortion.
# Test data: ../shared/testdata/visp-images-apriltag (SOURCE.txt, part 1).
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 615.16748050000001, 0., 312.18899540000001, 0.,
       615.16754149999997, 243.4373779, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
