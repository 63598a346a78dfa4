%YAML:1.0
---
image_width: 848
image_height: 800
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 285., 0., 424., 0., 285.5, 400., 0., 0., 1. ]
distortion_model: equidistant
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ -0.0022000000000000001, 0.036700000000000003,
       -0.034700000000000002, 0.0054999999999999997 ]
camera_name: t265 left/fisheye1
rectification_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 0.99995000041666526, -0.0099998333341666645, 0.,
       0.0099998333341666645, 0.99995000041666526, 0., 0., 0., 1. ]
projection_matrix: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 200., 0., 424., 0., 0., 200., 400., 0., 0., 0., 1., 0. ]
