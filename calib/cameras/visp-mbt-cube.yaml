%YAML:1.0
---
# Camera visp-mbt-cube. Source: ViSP's real cube tracking sequence visp-images mbt/cube/image*.png (640x480, size read from the
# images), camera of mbt/cube.xml: px = 547.7367575 py = 542.0744058 u0 = 338.7036994
# v0 = 234.5083345, no distortion. Test data: ../shared/testdata/visp-images-mbt-cube (SOURCE.txt).
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 547.73675749999995, 0., 338.7036994, 0., 542.07440580000002,
       234.50833449999999, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
