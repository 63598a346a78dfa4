%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 520., 0., 318.5, 0., 522., 241.5, 0., 0., 1. ]
distortion_model: rational_polynomial
distortion_coefficients: !!opencv-matrix
   rows: 8
   cols: 1
   dt: d
   data: [ 0.10000000000000001, -0.050000000000000003, 0.001,
       -0.00050000000000000001, 0.01, 0.40000000000000002, -0.02,
       0.0050000000000000001 ]
