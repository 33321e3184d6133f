# Camera images from the robot link: the MuJoCo renderer of the simulated robot, in this process
# or on a control server (pakt_env.backends.simulated.SimulatedRobot.render).
name: link                  # the camera source's name (the group option)
