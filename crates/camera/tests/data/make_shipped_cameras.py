"""Writes calib/cameras/*.yaml with cv::FileStorage (opencv-python-headless 4.14), each with a
provenance comment, and checks that OpenCV reads each back. Run from this folder:
    python make_shipped_cameras.py [OUTPUT_DIR]"""
import cv2, numpy as np, sys, os
out = sys.argv[1] if len(sys.argv) > 1 else "../../../../calib/cameras"
cams = [
 ("opencv-samples-left", 640, 480, (5.3591573396163199e+02, 5.3591573396163199e+02, 3.4228315473308373e+02, 2.3557082909788173e+02),
  "plumb_bob", [-2.6637260909660682e-01, -3.8588898922304653e-02, 1.7831947042852964e-03, -2.8122100441115472e-04, 2.3839153080878486e-01],
  """OpenCV samples/data/left01..left14.jpg (13 views, 9x6 chessboard, 0.025 m squares),
the reference single-camera calibration shipped with them: left_intrinsics.yml of OpenCV 4.6.0
samples/data (flags = CALIB_FIX_ASPECT_RATIO, avg reprojection error 0.3926 px), copied verbatim.
Test data: ../shared/testdata/opencv-samples-calib (SOURCE.txt). License: Apache-2.0 (OpenCV)."""),
 ("opencv-samples-left-visp", 640, 480, (536.9842688, 537.4209873, 344.1106726, 235.1740228),
  "plumb_bob", [-0.2672795402, 0, 0, 0, 0],
  """ViSP's calibration of the same 13 OpenCV left*.jpg images (ViSP ships them as
apps/calibration/intrinsic/data-chessboard/chessboard-01..13.jpg), from the program output in ViSP's
doc/tutorial/calibration/tutorial-calibration-intrinsic.dox (lagadic/visp efb30f05):
px = 536.9842688 py = 537.4209873 u0 = 344.1106726 v0 = 235.1740228 kud = -0.2672795402
kdu = 0.3081199235, global reprojection error 0.434 px. ViSP's undistorted-to-distorted model
u = u0 + px x (1 + kud r^2) is OpenCV's with k1 = kud and k2 = p1 = p2 = k3 = 0; kdu (ViSP's
approximate inverse) has no counterpart: undistortion here is exact. Caveat: with k1 alone,
r -> r (1 + k1 r^2) folds at r = 1.117 (distorted radius 0.745), so the 896 pixels of the image
corners beyond it (0.3%) have no ray under this model; unproject reports OutsideValidRegion there.
Test data: ../shared/testdata/visp-calibration-handeye/doc-excerpts/intrinsic-reference-output.txt."""),
 ("opencv-extra-calib1", 640, 480, (809.94790, 806.55964, 361.99611, 214.39514),
  "plumb_bob", [-0.12821, -0.39441, -0.00435, -0.00732, 0],
  """The reference of OpenCV's calibration test data opencv_extra testdata/cv/cameracalibration/calib1.dat
(7 views of a 7x5 grid, 640x480): J.-Y. Bouguet's Camera Calibration Toolbox printout at its end,
fc = [809.94790 806.55964], cc = [361.99611 214.39514], kc = [-0.12821 -0.39441 -0.00435 -0.00732]
(k3 fixed at 0: flags 14464 = CALIB_FIX_K3..K6). Bouguet's pixel convention (0,0 = centre of the
top-left pixel) is OpenCV's. Test data: ../shared/testdata/opencv-extra-calib (SOURCE.txt)."""),
 ("euroc-mh01-cam0", 752, 480, (458.654, 457.296, 367.215, 248.375),
  "plumb_bob", [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0],
  """EuRoC MAV dataset (ETH Zurich ASL), cam0 (MT9V034, 752x480), mav0/cam0/sensor.yaml:
intrinsics [fu, fv, cu, cv] = [458.654, 457.296, 367.215, 248.375], distortion_model
radial-tangential, distortion_coefficients [k1, k2, p1, p2] = [-0.28340811, 0.07395907,
0.00019359, 1.76187114e-05]. The intrinsics are quoted in ../shared/testdata/kornia-euroc-mh01-pair/
SOURCE.txt (frames of MH_01_easy); its distortion, marked there as quoted from memory, was checked
against several public copies of that sensor.yaml (identical digits). Dataset license uncertain
(see SOURCE.txt); these numbers are the published calibration."""),
 ("visp-apriltag", 640, 480, (615.1674805, 615.1675415, 312.1889954, 243.4373779),
  "plumb_bob", [0, 0, 0, 0, 0],
  """ViSP's real AprilTag image visp-images AprilTag/AprilTag.png (12 tags 36h11, 0.053 m), camera of
ViSP's test modules/detection/test/apriltag-with-dataset/catchAprilTag.cpp: px = 615.1674805
py = 615.1675415 u0 = 312.1889954 v0 = 243.4373779, no distortion.
Test data: ../shared/testdata/visp-images-apriltag (SOURCE.txt, part 1)."""),
 ("visp-apriltag-benchmark", 640, 480, (700, 700, 320, 240),
  "plumb_bob", [0, 0, 0, 0, 0],
  """ViSP's synthetic AprilTag benchmark renders visp-images AprilTag/benchmark/640x480 (8 families,
5 tags each): rendering camera px = py = 700, u0 = 320, v0 = 240, no distortion.
Test data: ../shared/testdata/visp-images-apriltag (SOURCE.txt, part 2)."""),
 ("visp-castle-simu", 640, 480, (700, 700, 320, 240),
  "plumb_bob", [0, 0, 0, 0, 0],
  """ViSP's synthetic castle sequence visp-images mbt-depth/Castle-simu (640x480 renders), camera of
Config/chateau.xml: px = py = 700, u0 = 320, v0 = 240, no distortion.
Test data: ../shared/testdata/visp-images-castle-simu (SOURCE.txt)."""),
 ("visp-mbt-cube", 640, 480, (547.7367575, 542.0744058, 338.7036994, 234.5083345),
  "plumb_bob", [0, 0, 0, 0, 0],
  """ViSP's real cube tracking sequence visp-images mbt/cube/image*.png (640x480, size read from the
images), camera of mbt/cube.xml: px = 547.7367575 py = 542.0744058 u0 = 338.7036994
v0 = 234.5083345, no distortion. Test data: ../shared/testdata/visp-images-mbt-cube (SOURCE.txt)."""),
 ("visp-franka-handeye", 640, 480, (607.5931396484375, 607.574951171875, 323.46282958984375, 243.25529479980469),
  "plumb_bob", [0, 0, 0, 0, 0],
  """ViSP's hand-eye calibration data (Franka Panda, eye-in-hand and eye-to-hand,
franka_image-1..8.png): apps/calibration/hand-eye/data-eye-in-hand/franka_camera.xml (same file
in data-eye-to-hand/): px = 607.5931396484375 py = 607.574951171875 u0 = 323.46282958984375
v0 = 243.25529479980469, kud = kdu = 0 (no distortion), 640x480.
Test data: ../shared/testdata/visp-calibration-handeye (SOURCE.txt, parts 1 and 2)."""),
 ("visp-franka-eye-to-hand-doc", 640, 480, (601.0670294, 602.4186662, 321.3921431, 236.8025954),
  "plumb_bob", [0.05663697965, 0, 0, 0, 0],
  """The intrinsics ViSP's eye-to-hand tutorial run used (franka_camera_visp.xml, not shipped
upstream), from the program output in ViSP's eye-to-hand tutorial (doc/tutorial/calibration/, lagadic/visp efb30f05):
px = 601.0670294 py = 602.4186662 u0 = 321.3921431 v0 = 236.8025954 kud = 0.05663697965
kdu = -0.05584121348; ViSP's kud model is OpenCV's with k1 = kud (kdu has no counterpart).
Use it to reproduce that run's reference rMc / eMo.
Test data: ../shared/testdata/visp-calibration-handeye/doc-excerpts/eye-to-hand-reference-output.txt."""),
 ("visp-rbt-color", 640, 480, (607.178466796875, 607.2342529296875, 321.39129638671875, 241.91822814941406),
  "plumb_bob", [0, 0, 0, 0, 0],
  """ViSP's RGB-D AprilTag-grid sequence visp-images rbt/sequence (color_image_*.png, 640x480),
color camera of camera.xml (the same values as cam.json): px = 607.178466796875
py = 607.2342529296875 u0 = 321.39129638671875 v0 = 241.91822814941406, no distortion.
Test data: ../shared/testdata/visp-images-rbt-apriltag-seq (SOURCE.txt)."""),
 ("visp-circles", 320, 240, (272.3968612, 268.6672142, 163.1810262, 112.9659689),
  "plumb_bob", [0.03120756464, 0, 0, 0, 0],
  """ViSP's circles-grid calibration images apps/calibration/intrinsic/data-circles/circles-01..05.jpg
(320x240, 6x6 circles, 0.034 m), ViSP's result with distortion from
doc/tutorial/calibration/tutorial-calibration-intrinsic.dox: px = 272.3968612 py = 268.6672142
u0 = 163.1810262 v0 = 112.9659689 kud = 0.03120756464 kdu = -0.03087352596 (OpenCV k1 = kud).
Test data: ../shared/testdata/visp-calibration-handeye (SOURCE.txt, part 3)."""),
]
for name, w, h, (fx, fy, cx, cy), model, d, comment in cams:
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    D = np.array(d, dtype=np.float64).reshape(-1, 1)
    tmp = os.path.join(out, name + ".tmp.yaml")
    fs = cv2.FileStorage(tmp, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", w); fs.write("image_height", h)
    fs.write("camera_matrix", K); fs.write("distortion_model", model)
    fs.write("distortion_coefficients", D); fs.release()
    text = open(tmp).read(); os.remove(tmp)
    head, body = text.split("---\n", 1)
    c = "".join("# " + l + "\n" for l in ("Camera " + name + ". Source: " + comment).split("\n"))
    c += "# Written with cv::FileStorage (OpenCV 4.14); layout documented in crates/camera/src/file/mod.rs.\n"
    open(os.path.join(out, name + ".yaml"), "w").write(head + "---\n" + c + body)
    # read back with OpenCV
    fs = cv2.FileStorage(os.path.join(out, name + ".yaml"), cv2.FILE_STORAGE_READ)
    K2 = fs.getNode("camera_matrix").mat(); D2 = fs.getNode("distortion_coefficients").mat()
    assert (K2 == K).all() and (D2 == D).all() and fs.getNode("image_width").real() == w, name
    print(name, "ok")
