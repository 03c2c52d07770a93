"""Facts of the RoboCup Standard Platform League (2011 rules) that more than one package needs.

The vision pipeline measures the ball's and the goal's distance from their apparent sizes and
the simulator renders them: both take their sizes from here. The rest of the field's
dimensions are the simulator's business (``hal.sim.scene.SplField``).
"""

BALL_RADIUS_M = 0.0325  # the orange street-hockey ball, 65 mm across
GOAL_POST_DIAMETER_M = 0.1
GOAL_HEIGHT_M = 0.8  # the crossbar's axis above the ground
GOAL_INNER_WIDTH_M = 1.4  # between the posts' inner edges
#: Between the two posts' axes.
GOAL_POST_SPACING_M = GOAL_INNER_WIDTH_M + GOAL_POST_DIAMETER_M
