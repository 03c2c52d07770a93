"""Facts of the RoboCup Standard Platform League (2011 rules) that more than one package needs.

The vision pipeline measures the ball's distance from its apparent size and the simulator
renders it: both take its size from here. The rest of the field's dimensions are the
simulator's business (``hal.sim.scene.SplField``).
"""

BALL_RADIUS_M = 0.0325  # the orange street-hockey ball, 65 mm across
