# Where one robot of a worker's app stands, as its app last said: one box per
# moving part (cobuild_msgs/SpaceBox, site frame). Another worker's robot may
# not move through it: a claim whose swept space comes within the clearance
# of it waits until this robot has moved away.
string worker
string robot
cobuild_msgs/SpaceBox[] space
