%YAML:1.0
---
# Camera visp-franka-eye-to-hand-doc. Source: The intrinsics ViSP's eye-to-hand tutorial run used (franka_camera_visp.xml, not shipped
# upstream), from the program output in ViSP's eye-to-hand tutorial (doc/tutorial/calibration/, lagadic/visp efb30f05):
# px = 601.0670294 py = 602.4186662 u0 = 321.3921431 v0 = 236.8025954 kud = 0.05663697965
# kdu = -0.05584121348; ViSP's kud model is OpenCV's with k1 = kud (kdu has no counterpart).
# Use it to reproduce that run's reference rMc / eMo.
# Test data: ../shared/testdata/visp-calibration-handeye/doc-excerpts/eye-to-hand-reference-output.txt.
# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 601.06702940000002, 0., 321.3921431, 0., 602.41866619999996,
       236.8025954, 0., 0., 1. ]
distortion_model: plumb_bob
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0.056636979650000002, 0., 0., 0., 0. ]
