# A task the site authority gave a worker, not yet ended.
string target_id
string destination_id
# The worker's name (their app's), and the robot that does it.
string worker
string robot
# The robot has started it.
bool started
# The space its motion sweeps, reserved against the other robots'.
cobuild_msgs/SpaceBox[] swept
