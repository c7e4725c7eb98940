"""Robots as the core sees them: the robot-family contract (:mod:`.family`), the design plane a family's
variables span, and the robot description every simulator and writer takes. No concrete robot lives here: the
paper's box quadruped is the plugin ``glamdring_robot_quadruped``.
"""
