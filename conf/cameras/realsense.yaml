# The paper's two Intel RealSense D405 wrist cameras (hardware table), read on the policy PC
# through pyrealsense2 (pip install "pakt[realsense]"); pakt_env.backends.cameras.RealSenseCameras.
# Each image is the newest colour frame, cropped to `crop` (pixels of the raw frame: [x0, y0, x1, y1];
# null: the central square) and resized to the env's image_size with area interpolation.
name: realsense             # the camera source's name (the group option)
width: 1280          # raw colour resolution [px] (paper: 1280 x 720)
height: 720                 # raw colour resolution [px], height
fps: 15              # frame rate [Hz]: a 40 ms exposure does not fit the 33 ms period of 30 fps
exposure_us: 40000   # manual exposure [us] (paper); 0: the camera's auto exposure
timeout_s: 1.0       # no new frame for this long: the env raises, naming the camera
devices:             # one entry per camera of the observation; serials as printed by `rs-enumerate-devices`
  wrist_1: {serial: "", crop: null}
  wrist_2: {serial: "", crop: null}
