"""Runtime: the layer that puppeteers Olaf as on the robot (paper, "Runtime").

``show``: the show functions' mechanisms, functional -> actuator maps, actuator-space PD and the
jaw feedforward. The animation engine, policy switching and the sim-to-sim loop follow.
"""
