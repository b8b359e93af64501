# One change of a robot's people monitor (speed and separation monitoring),
# as the worker's app journals it, on /cobuild/site/safety (reliable,
# volatile, keep last 50) under a site authority, which keeps each in its
# journal's safety table: the site's own log of every robot's stops.
# Supervisory, not a safety-rated function.

# header.stamp: when it changed.
std_msgs/Header header
# The worker whose app runs the robot, and the robot (as the site knows it).
string worker
string robot
# The state entered: RUNNING, SLOWED 40 % (ana), STOPPED: person ana,
# STOPPED: no data from …, STOPPED: bo said stop, nobody tracked.
string state
# In words: the person and their source, d, S_p and each term, the speed,
# who resumed.
string detail
