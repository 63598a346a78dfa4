"""Writes opencv-rational.yaml and opencv-fisheye.yaml with cv::FileStorage (opencv-python-headless
4.14): the files crates/camera/tests/files.rs expects CameraFile::to_opencv_yaml to reproduce byte
for byte. Run: python make_opencv_fixtures.py"""
import cv2
import numpy as np


def write(path, w, h, K, model, D, name=None, R=None, P=None):
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", w)
    fs.write("image_height", h)
    fs.write("camera_matrix", K)
    fs.write("distortion_model", model)
    fs.write("distortion_coefficients", np.array(D, dtype=np.float64).reshape(-1, 1))
    if name is not None:
        fs.write("camera_name", name)
    if R is not None:
        fs.write("rectification_matrix", R)
    if P is not None:
        fs.write("projection_matrix", P)
    fs.release()


K = np.array([[520.0, 0, 318.5], [0, 522.0, 241.5], [0, 0, 1.0]])
write("opencv-rational.yaml", 640, 480, K, "rational_polynomial",
      [0.1, -0.05, 0.001, -0.0005, 0.01, 0.4, -0.02, 0.005])
Kf = np.array([[285.0, 0, 424.0], [0, 285.5, 400.0], [0, 0, 1.0]])
c, s = np.cos(0.01), np.sin(0.01)
R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
P = np.array([[200.0, 0, 424.0, 0], [0, 200.0, 400.0, 0], [0, 0, 1.0, 0]])
write("opencv-fisheye.yaml", 848, 800, Kf, "equidistant", [-0.0022, 0.0367, -0.0347, 0.0055],
      name="t265 left/fisheye1", R=R, P=P)
