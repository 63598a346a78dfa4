"""Reference values from OpenCV itself for crates/camera/tests/opencv_reference.rs.

Run with opencv-python-headless 4.14 (pip install "opencv-python-headless<5" numpy):
    python opencv_reference.py > opencv_reference.txt
Each camera line is followed by
  project X Y Z u v J00 J01 J02 J10 J11 J12   (cv2.projectPoints / cv2.fisheye.projectPoints with
                                                rvec = tvec = 0; J = d(u,v)/d(tvec) = d(u,v)/d(X,Y,Z))
  unproject u v x y                            (cv2.undistortPointsIter / cv2.fisheye.undistortPoints,
                                                criteria COUNT+EPS 1000, 1e-16 (fisheye 1e-14): normalized
                                                coordinates)
"""
import cv2
import numpy as np

CAMERAS = [
    # name, width, height, fx, fy, cx, cy, model, coefficients (OpenCV order)
    ("opencv-samples-left", 640, 480, 5.3591573396163199e+02, 5.3591573396163199e+02,
     3.4228315473308373e+02, 2.3557082909788173e+02, "plumb_bob",
     [-2.6637260909660682e-01, -3.8588898922304653e-02, 1.7831947042852964e-03,
      -2.8122100441115472e-04, 2.3839153080878486e-01]),
    ("euroc-mh01-cam0", 752, 480, 458.654, 457.296, 367.215, 248.375, "plumb_bob",
     [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0.0]),
    ("rational", 640, 480, 520.0, 522.0, 318.5, 241.5, "rational_polynomial",
     [0.1, -0.05, 0.001, -0.0005, 0.01, 0.4, -0.02, 0.005]),
    ("fisheye", 848, 800, 285.0, 285.5, 424.0, 400.0, "equidistant",
     [-0.0022, 0.0367, -0.0347, 0.0055]),
]

rng = np.random.default_rng(20240601)
crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-16)
crit_fisheye = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 1000, 1e-14)
for name, w, h, fx, fy, cx, cy, model, coeffs in CAMERAS:
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    D = np.array(coeffs, dtype=np.float64)
    print("camera", name, w, h, repr(fx), repr(fy), repr(cx), repr(cy), model,
          " ".join(repr(c) for c in coeffs))
    fisheye = model == "equidistant"
    # 3-D points whose pixels fall on the image (drawn in pixel space, then unprojected
    # approximately by the pinhole; only the 3-D point matters).
    for _ in range(8):
        u0, v0 = rng.uniform(0.05 * w, 0.95 * w), rng.uniform(0.05 * h, 0.95 * h)
        Z = rng.uniform(0.5, 5.0)
        P = np.array([[(u0 - cx) / fx * Z, (v0 - cy) / fy * Z, Z]])
        if fisheye:
            uv, J = cv2.fisheye.projectPoints(P.reshape(1, 1, 3), np.zeros(3), np.zeros(3), K, D)
            # Columns: f (2), c (2), k (4), rvec (3), tvec (3), alpha (1).
            Jt = J[:, 11:14]
        else:
            uv, J = cv2.projectPoints(P, np.zeros(3), np.zeros(3), K, D)
            # Columns: rvec (3), tvec (3), f (2), c (2), distortion.
            Jt = J[:, 3:6]
        u, v = uv.reshape(2)
        print("project", *(repr(float(c)) for c in P[0]), repr(float(u)), repr(float(v)),
              *(repr(float(c)) for c in Jt.reshape(6)))
    for _ in range(8):
        u, v = rng.uniform(0, w - 1), rng.uniform(0, h - 1)
        src = np.array([[[u, v]]])
        if fisheye:
            # cv::fisheye stops on the Newton step |d theta| < eps and reports points that did not
            # meet it as -1e6: 1e-14 is reachable and, Newton converging quadratically, exact.
            xy = cv2.fisheye.undistortPoints(src, K, D, criteria=crit_fisheye)
        else:
            xy = cv2.undistortPointsIter(src, K, D, None, None, crit)
        x, y = xy.reshape(2)
        print("unproject", repr(u), repr(v), repr(float(x)), repr(float(y)))
